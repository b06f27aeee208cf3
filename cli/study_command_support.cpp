#include "cli/study_command_support.h"

#include <filesystem>
#include <fstream>

#include "core/config.h"

namespace digihyd {

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) throw InputError("cannot write " + path);
}

std::string StudyPartialDir(const std::string& out_dir) {
  std::filesystem::path p =
      std::filesystem::absolute(std::filesystem::path(out_dir)).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  return p.string() + ".partial";
}

std::string StudyResumeHint(const std::string& command_line) {
  if (command_line.find(" --resume") != std::string::npos) return command_line;
  return command_line + " --resume";
}

}  // namespace digihyd
