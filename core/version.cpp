#include "core/version.h"

#include "digihyd_build_info.h"  // generated: DIGIHYD_VERSION, DIGIHYD_GIT_REVISION

namespace digihyd {

std::string_view Version() { return DIGIHYD_VERSION; }

std::string_view GitRevision() { return DIGIHYD_GIT_REVISION; }

std::string VersionString() {
  std::string s(Version());
  if (!GitRevision().empty()) s += " (git " + std::string(GitRevision()) + ")";
  return s;
}

}  // namespace digihyd
