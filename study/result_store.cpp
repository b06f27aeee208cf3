#include "study/result_store.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {

namespace fs = std::filesystem;

namespace {

bool IsPartName(const std::string& name) {
  if (name == "results.jsonl") return true;
  const std::string prefix = "results.rank", suffix = ".jsonl";
  if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return false;
  }
  const std::string digits =
      name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  return digits.find_first_not_of("0123456789") == std::string::npos;
}

std::vector<fs::path> Parts(const std::string& dir) {
  std::vector<fs::path> parts;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return parts;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file(ec) && IsPartName(e.path().filename().string()))
      parts.push_back(e.path());
  }
  std::sort(parts.begin(), parts.end());
  return parts;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) throw InputError(fmt::format("cannot read study results {}", p.string()));
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The first top-level key whose value differs, for the message.
std::string FirstDifference(const nlohmann::json& stored, const nlohmann::json& now) {
  if (!stored.is_object() || !now.is_object()) return "the study description";
  for (const auto& [k, v] : now.items()) {
    if (!stored.contains(k)) return fmt::format("'{}' (absent there)", k);
    if (stored.at(k) != v) {
      const std::string a = stored.at(k).dump(), b = v.dump();
      if (a.size() + b.size() < 120) return fmt::format("'{}' ({} there, {} now)", k, a, b);
      return fmt::format("'{}'", k);
    }
  }
  for (const auto& [k, v] : stored.items()) {
    if (!now.contains(k)) return fmt::format("'{}' (absent now)", k);
  }
  return "the study description";
}

void WriteAll(int fd, const std::string& text, const std::string& path) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(fmt::format("cannot write {}: {}", path, std::strerror(errno)));
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

std::string Line(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace

ResultStore::ResultStore(std::string dir, nlohmann::json header)
    : dir_(std::move(dir)), header_(std::move(header)) {}

ResultStore::~ResultStore() {
  if (fd_ >= 0) ::close(fd_);
}

std::string ResultStore::PartName(int rank, int size) {
  return size <= 1 ? "results.jsonl" : fmt::format("results.rank{}.jsonl", rank);
}

bool ResultStore::HasParts() const { return !Parts(dir_).empty(); }

bool ResultStore::ParseRecord(const nlohmann::json& line, JobRecord* out) {
  if (!line.is_object()) return false;
  const auto id = line.find("id");
  const auto status = line.find("status");
  if (id == line.end() || !id->is_string() || status == line.end() || !status->is_string()) {
    return false;
  }
  JobRecord r;
  r.id = id->get<std::string>();
  r.ok = status->get<std::string>() == "ok";
  if (!r.ok && status->get<std::string>() != "failed") return false;
  if (const auto e = line.find("error"); e != line.end() && e->is_string()) {
    r.error = e->get<std::string>();
  }
  if (const auto res = line.find("result"); res != line.end()) r.result = *res;
  r.line = line;
  *out = std::move(r);
  return true;
}

std::map<std::string, JobRecord> ResultStore::ReadAll() const {
  std::map<std::string, JobRecord> records;
  for (const fs::path& part : Parts(dir_)) {
    const std::string text = Slurp(part);
    std::size_t pos = 0;
    int line_no = 0;
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      if (nl == std::string::npos) break;  // an interrupted write: that job runs again
      const std::string line = text.substr(pos, nl - pos);
      pos = nl + 1;
      ++line_no;
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded()) {
        throw InputError(
            fmt::format("{}:{}: malformed study result (not JSON)", part.string(), line_no));
      }
      if (line_no == 1) {
        if (!j.is_object() || j.value("format", "") != kFormat || !j.contains("study")) {
          throw InputError(
              fmt::format("{}:1: not a digihyd study results file (expected the "
                          "header {{\"format\": \"{}\", ...}})",
                          part.string(), kFormat));
        }
        if (j.at("study") != header_) {
          throw InputError(fmt::format(
              "{}: results of a different study ({} differs); remove {} to start afresh",
              part.string(), FirstDifference(j.at("study"), header_), dir_));
        }
        continue;
      }
      JobRecord r;
      if (!ParseRecord(j, &r)) {
        throw InputError(
            fmt::format("{}:{}: malformed study result (expected an object with "
                        "\"id\" and \"status\" ok|failed)",
                        part.string(), line_no));
      }
      records.emplace(r.id, std::move(r));  // the first record of an id wins
    }
  }
  return records;
}

void ResultStore::OpenPart(int rank, int size) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw InputError(fmt::format("cannot create study folder {}: {}", dir_, ec.message()));
  part_path_ = (fs::path(dir_) / PartName(rank, size)).string();
  // Cut an unterminated last line (a write interrupted by a kill) so the next record starts on
  // a line of its own.
  std::uintmax_t keep = 0;
  bool exists = fs::exists(part_path_, ec);
  if (exists) {
    const std::string text = Slurp(part_path_);
    const std::size_t last_nl = text.rfind('\n');
    keep = last_nl == std::string::npos ? 0 : last_nl + 1;
    if (keep != text.size()) fs::resize_file(part_path_, keep, ec);
    if (ec) throw InputError(fmt::format("cannot repair {}: {}", part_path_, ec.message()));
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::open(part_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw InputError(
        fmt::format("cannot open {} for writing: {}", part_path_, std::strerror(errno)));
  }
  if (keep == 0) {
    WriteAll(fd_, Line({{"format", kFormat}, {"study", header_}}), part_path_);
  }
}

void ResultStore::Append(const nlohmann::json& record) {
  const std::string text = Line(record);
  std::lock_guard<std::mutex> lock(mutex_);
  if (fd_ < 0) throw std::runtime_error("study results: no part open for writing");
  WriteAll(fd_, text, part_path_);
}

}  // namespace digihyd
