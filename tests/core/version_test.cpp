#include "core/version.h"

#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

TEST(VersionTest, ProjectVersionIsMajorMinorPatch) {
  const std::string v(Version());
  int major = -1, minor = -1, patch = -1;
  ASSERT_EQ(std::sscanf(v.c_str(), "%d.%d.%d", &major, &minor, &patch), 3) << v;
  EXPECT_GE(major, 0);
}

TEST(VersionTest, StringNamesTheRevisionWhenThereIsOne) {
  const std::string s = VersionString();
  EXPECT_EQ(s.rfind(std::string(Version()), 0), 0u) << s;
  if (GitRevision().empty()) {
    EXPECT_EQ(s, std::string(Version()));
  } else {
    EXPECT_NE(s.find("(git " + std::string(GitRevision()) + ")"), std::string::npos) << s;
  }
}

}  // namespace
}  // namespace digihyd
