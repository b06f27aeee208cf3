#include "cli/completion.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

// What bash completes for the words of a command line (the last one being typed, '' when
// empty), with the script generated from `app`.
std::string Complete(const CLI::App& app, const std::string& words) {
  const std::filesystem::path script =
      std::filesystem::temp_directory_path() /
      ("digihyd-completion-" +
       std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".bash");
  std::ofstream(script) << BashCompletion(app) << "COMP_WORDS=(" << words << ")\n"
                        << "COMP_CWORD=$((${#COMP_WORDS[@]} - 1))\n_tool\n"
                        << "echo \"${COMPREPLY[*]}\"\n";
  const std::string cmd = "bash " + script.string();
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  std::filesystem::remove(script);
  if (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

class CompletionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    app_.set_version_flag("--version", "1");
    auto* run = app_.add_subcommand("run", "Run");
    run->add_option("--config", text_, "file");
    run->add_option("--cycles", number_, "count");
    run->add_flag("--json", flag_, "flag");
    auto* fit = app_.add_subcommand("fit-log", "Fit");
    fit->add_option("--loss", text_, "loss")->check(CLI::IsMember({"huber", "cauchy"}));
  }
  CLI::App app_{"tool", "tool"};
  std::string text_;
  int number_ = 0;
  bool flag_ = false;
};

TEST_F(CompletionTest, SubcommandsAndTopLevelFlags) {
  EXPECT_EQ(Complete(app_, "tool ''"), "run fit-log --help --version");
  EXPECT_EQ(Complete(app_, "tool f"), "fit-log");
}

TEST_F(CompletionTest, OptionsOfTheSubcommand) {
  EXPECT_EQ(Complete(app_, "tool run --c"), "--config --cycles");
  EXPECT_EQ(Complete(app_, "tool run --json --j"), "--json");
}

TEST_F(CompletionTest, ValuesOfAnOption) {
  EXPECT_EQ(Complete(app_, "tool fit-log --loss ''"), "huber cauchy");
  EXPECT_EQ(Complete(app_, "tool fit-log --loss c"), "cauchy");
  // A number has no completion; a text value completes file names.
  EXPECT_EQ(Complete(app_, "tool run --cycles ''"), "");
  EXPECT_EQ(Complete(app_, "tool run --config /proc/self/statu"), "/proc/self/status");
}

}  // namespace
}  // namespace digihyd
