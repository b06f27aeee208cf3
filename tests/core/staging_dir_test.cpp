#include "core/staging_dir.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

namespace fs = std::filesystem;

class StagingDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / "digihyd-staging-dir-test";
    fs::remove_all(base_);
    fs::create_directories(base_);
  }
  void TearDown() override { fs::remove_all(base_); }
  std::size_t Entries() const {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(base_)) ++n;
    return n;
  }
  fs::path base_;
};

TEST_F(StagingDirTest, RemovedUnlessCommitted) {
  const fs::path out = base_ / "out";
  {
    StagingDir s(out.string());
    std::ofstream(s.File("x.txt")) << "x";
    EXPECT_TRUE(fs::exists(s.path()));
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(Entries(), 0u);  // nothing left behind
}

TEST_F(StagingDirTest, CommitReplacesAnExistingFolderWhole) {
  const fs::path out = base_ / "out";
  fs::create_directories(out);
  std::ofstream(out / "old.txt") << "old";
  {
    StagingDir s(out.string());
    std::ofstream(s.File("new.txt")) << "new";
    s.Commit();
  }
  EXPECT_TRUE(fs::exists(out / "new.txt"));
  EXPECT_FALSE(fs::exists(out / "old.txt"));
  EXPECT_EQ(Entries(), 1u);  // only the output folder, no staging or aside folder
}

TEST_F(StagingDirTest, BadTargetsAreInputErrors) {
  std::ofstream(base_ / "file") << "x";
  EXPECT_THROW(StagingDir((base_ / "file").string()), InputError);
  EXPECT_THROW(StagingDir((base_ / "missing" / "out").string()), InputError);
  try {
    StagingDir((base_ / "missing" / "out").string());
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("parent folder"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace digihyd
