#include "core/data_dir.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

TEST(DataDirTest, EnvironmentWins) {
  EXPECT_EQ(DataDirFor("/srv/digihyd-data/", "/opt/digihyd/bin/digihyd"), "/srv/digihyd-data/");
  EXPECT_EQ(DataDirFor("/srv/a/../b", "/opt/digihyd/bin/digihyd"), "/srv/b");
}

TEST(DataDirTest, EmptyEnvironmentIsUnset) {
  EXPECT_EQ(DataDirFor("", "/opt/digihyd/bin/digihyd"),
            DataDirFor(nullptr, "/opt/digihyd/bin/digihyd"));
}

TEST(DataDirTest, RelativeToTheProgramNotTheBuild) {
  // The install layout: <prefix>/bin/digihyd -> <prefix>/share/digihyd, wherever the prefix is.
  EXPECT_EQ(DataDirFor(nullptr, "/opt/digihyd/bin/digihyd"), "/opt/digihyd/share/digihyd");
  EXPECT_EQ(DataDirFor(nullptr, "/home/u/moved/bin/digihyd"), "/home/u/moved/share/digihyd");
}

TEST(DataDirTest, ShippedConfigPathFollowsTheEnvironment) {
  ASSERT_EQ(setenv("DIGIHYD_DATA_DIR", "/tmp/digihyd-data-dir-test", 1), 0);
  EXPECT_EQ(ShippedConfigPath("w20-exhaust-3p3.yaml"),
            "/tmp/digihyd-data-dir-test/configs/w20-exhaust-3p3.yaml");
  ASSERT_EQ(unsetenv("DIGIHYD_DATA_DIR"), 0);
  // Unset: next to this test program, not in the source tree.
  EXPECT_EQ(DataDir(), DataDirFor(nullptr, std::filesystem::read_symlink("/proc/self/exe")));
}

}  // namespace
}  // namespace digihyd
