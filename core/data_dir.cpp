#include "core/data_dir.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

#ifndef DIGIHYD_RELATIVE_DATA_DIR
#define DIGIHYD_RELATIVE_DATA_DIR "../share/digihyd"
#endif

namespace digihyd {

std::string DataDirFor(const char* env_value, const std::string& program_path) {
  namespace fs = std::filesystem;
  if (env_value != nullptr && *env_value != '\0') return fs::path(env_value).lexically_normal();
  const fs::path program_dir = fs::path(program_path).parent_path();
  return (program_dir / DIGIHYD_RELATIVE_DATA_DIR).lexically_normal();
}

std::string DataDir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  // Without /proc the program's folder is unknown: look next to the working folder.
  return DataDirFor(std::getenv("DIGIHYD_DATA_DIR"), ec ? "./digihyd" : exe.string());
}

std::string ShippedConfigPath(const std::string& name) { return DataDir() + "/configs/" + name; }

}  // namespace digihyd
