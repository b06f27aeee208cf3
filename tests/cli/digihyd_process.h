#pragma once
// Test fixture for end-to-end tests of the digihyd program: a fresh folder per test, running
// the program with stdout and stderr captured, and the checks every command shares.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace digihyd::test_support {

struct ProcessResult {
  int status = -1;  // exit status; -1 when killed by a signal
  std::string out, err;
};

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline int CountLines(const std::string& s) {
  return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}

// Starts `command` (a shell command line) and sends it `signal` once the results file `results`
// holds `records` records after its header line; returns the raw wait status.
inline int RunUntilRecordsThenSignal(const std::string& command,
                                     const std::filesystem::path& results, int records,
                                     int signal) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (CountLines(Slurp(results)) < records + 1 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  kill(pid, signal);
  int raw = 0;
  waitpid(pid, &raw, 0);
  return raw;
}

class DigihydProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           (std::string("digihyd-") + info->test_suite_name() + "-" + info->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The shell command running `digihyd ARGS` with its output captured into the test folder.
  std::string Command(const std::string& args) const {
    return std::string(DIGIHYD_EXE) + " " + args + " >" + (dir_ / "stdout.txt").string() + " 2>" +
           (dir_ / "stderr.txt").string();
  }
  // The result of a finished Command from its raw wait status.
  ProcessResult Collect(int raw_status) const {
    ProcessResult r;
    r.status = WIFEXITED(raw_status) ? WEXITSTATUS(raw_status) : -1;
    r.out = Slurp(dir_ / "stdout.txt");
    r.err = Slurp(dir_ / "stderr.txt");
    return r;
  }
  ProcessResult Run(const std::string& args) const {
    return Collect(std::system(Command(args).c_str()));
  }

  std::filesystem::path Write(const std::string& name, const std::string& text) const {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  static std::string Config(const std::string& name) {
    return std::string(DIGIHYD_SOURCE) + "/configs/" + name;
  }

  // One line on stderr.
  static void ExpectOneLine(const std::string& err) {
    ASSERT_FALSE(err.empty());
    EXPECT_EQ(err.find('\n'), err.size() - 1) << err;
  }

  std::filesystem::path dir_;
};

}  // namespace digihyd::test_support
