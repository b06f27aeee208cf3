#include "cli/study_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {

namespace fs = std::filesystem;

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) throw InputError("cannot write " + path);
}

std::string PartialDir(const std::string& out_dir) {
  fs::path p = fs::absolute(fs::path(out_dir)).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  return p.string() + ".partial";
}

void CheckNoLeftoverResults(const std::string& partial, bool resume, const std::string& what) {
  std::error_code ec;
  if (!resume && fs::exists(partial, ec)) {
    throw InputError(fmt::format(
        "{} holds the results of an interrupted {}: add --resume to continue it, or remove "
        "that folder",
        partial, what));
  }
}

void CheckSettledCycles(int settled_cycles, int cycles) {
  if (settled_cycles > cycles) {
    throw InputError(fmt::format(
        "--settled {} is more than --cycles {}: the settled cycles are the last K of the run",
        settled_cycles, cycles));
  }
}

std::string ResumeCommand(const std::string& command_line) {
  return command_line.find(" --resume") != std::string::npos ? command_line
                                                             : command_line + " --resume";
}

void ReportInterrupted(const std::string& what, int done, std::size_t total,
                       const std::string& unit, const std::string& partial,
                       const std::string& command_line) {
  const std::string hint = ResumeCommand(command_line);
  std::fprintf(stderr,
               "digihyd: %s interrupted: %d of %zu %s done, kept in %s/\n"
               "digihyd: resume with: %s\n",
               what.c_str(), done, total, unit.c_str(), partial.c_str(), hint.c_str());
}

}  // namespace digihyd
