#include "study/study_job.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {

ConfigSource ConfigSource::FromFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(fmt::format("cannot read config file '{}' (a directory)", path));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("cannot read config file '{}'", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  return {path, ss.str()};
}

std::vector<ConfigOverride> StudyJob::AllOverrides() const {
  std::vector<ConfigOverride> all;
  if (point) all = PointOverrides(*point);
  all.insert(all.end(), overrides.begin(), overrides.end());
  return all;
}

std::string TextFingerprint(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return fmt::format("{:016x}", h);
}

double SimulationCostHint(int cycles, double rpm) {
  return rpm > 0.0 ? cycles * 120.0 / rpm : static_cast<double>(cycles);
}

}  // namespace digihyd
