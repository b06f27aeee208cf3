#pragma once
// Where the shipped data (configs/) is found at run time, so that an installed or moved program
// does not depend on the source tree that built it:
//   1. $DIGIHYD_DATA_DIR, a folder holding configs/, when set and not empty;
//   2. otherwise <folder of the running program>/<relative data dir>, the install layout's
//      bin/ -> share/digihyd (cmake/DigihydInstall.cmake). The build tree mirrors that layout
//      next to build/cli/digihyd with a link to the source configs.

#include <string>

namespace digihyd {

// The rule above for a given environment value (nullptr: unset) and program path; the result
// is lexically normal ("/opt/digihyd/bin/digihyd" -> "/opt/digihyd/share/digihyd").
std::string DataDirFor(const char* env_value, const std::string& program_path);
// For this process: $DIGIHYD_DATA_DIR and /proc/self/exe.
std::string DataDir();
// DataDir() + "/configs/" + name.
std::string ShippedConfigPath(const std::string& name);

}  // namespace digihyd
