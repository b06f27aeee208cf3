#pragma once
// The version of this build: the project version (top-level CMakeLists.txt) and, when built
// from a git checkout, the revision it was built from ("-dirty" when the tree had changes).

#include <string>
#include <string_view>

namespace digihyd {

std::string_view Version();      // "0.1.0"
std::string_view GitRevision();  // "b957840a1c2d", "b957840a1c2d-dirty", or "" outside git
// "0.1.0 (git b957840a1c2d)", or "0.1.0" outside git.
std::string VersionString();

}  // namespace digihyd
