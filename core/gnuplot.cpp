#include "core/gnuplot.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace digihyd {

namespace {

// Single-quoted for sh: ' becomes '\''.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

}  // namespace

bool GnuplotAvailable() {
  static const bool available = std::system("command -v gnuplot >/dev/null 2>&1") == 0;
  return available;
}

GnuplotRun::GnuplotRun(const std::string& script) {
  if (!GnuplotAvailable()) {
    error_ = "gnuplot not found on PATH";
    return;
  }
  // gnuplot reads a script file with buffered I/O; fed through a pipe it reads its input a
  // few bytes at a time (several times slower for scripts carrying data).
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::temp_directory_path(ec);
  std::string path = ((ec ? std::filesystem::path("/tmp") : dir) / "digihyd-plot-XXXXXX").string();
  const int fd = mkstemp(path.data());
  if (fd < 0) {
    error_ = "could not create a temporary gnuplot script";
    return;
  }
  script_path_ = path;
  std::FILE* f = fdopen(fd, "wb");
  if (f == nullptr) close(fd);
  const bool written = f != nullptr &&
                       std::fwrite(script.data(), 1, script.size(), f) == script.size() &&
                       std::fclose(f) == 0;
  if (!written) {
    error_ = "could not write the temporary gnuplot script " + path;
    return;
  }
  pipe_ = popen(("gnuplot " + ShellQuote(path) + " 2>&1").c_str(), "r");
  if (pipe_ == nullptr) error_ = "could not start gnuplot";
}

GnuplotRun::~GnuplotRun() { Wait(nullptr); }

bool GnuplotRun::Wait(std::string* error) {
  if (!waited_) {
    waited_ = true;
    if (pipe_ != nullptr) {
      std::string output;
      char buf[512];
      for (std::size_t n; (n = std::fread(buf, 1, sizeof(buf), pipe_)) > 0;) {
        if (output.size() < 4096) output.append(buf, n);
      }
      const int status = pclose(pipe_);
      pipe_ = nullptr;
      ok_ = status == 0;
      if (!ok_) {
        error_ = "gnuplot exited with status " + std::to_string(status);
        // gnuplot echoes the failing line, a caret, then "file", line N: what went wrong.
        const std::size_t end = output.find_last_not_of(" \n\t");
        if (end != std::string::npos) {
          const std::size_t nl = output.rfind('\n', end);
          const std::size_t start = nl == std::string::npos ? 0 : nl + 1;
          error_ += ": " + output.substr(start, end - start + 1);
        }
      }
    }
    if (!script_path_.empty()) std::remove(script_path_.c_str());
  }
  if (!ok_ && error != nullptr) *error = error_;
  return ok_;
}

bool RunGnuplot(const std::string& script, std::string* error) {
  return GnuplotRun(script).Wait(error);
}

std::vector<std::size_t> EnvelopeSampleIndices(const std::vector<const double*>& series,
                                               std::size_t n, std::size_t bins) {
  std::vector<std::size_t> keep;
  if (bins == 0 || n <= 4 * bins) {
    keep.resize(n);
    for (std::size_t i = 0; i < n; ++i) keep[i] = i;
    return keep;
  }
  keep.reserve(bins * (2 + 2 * series.size()));
  std::vector<std::size_t> in_bin;
  for (std::size_t b = 0; b < bins; ++b) {
    const std::size_t lo = n * b / bins, hi = n * (b + 1) / bins;  // [lo, hi), never empty
    in_bin.assign({lo, hi - 1});
    for (const double* y : series) {
      std::size_t i_min = lo, i_max = lo;
      for (std::size_t i = lo; i < hi; ++i) {
        if (y[i] < y[i_min] || std::isnan(y[i_min])) i_min = i;
        if (y[i] > y[i_max] || std::isnan(y[i_max])) i_max = i;
      }
      in_bin.push_back(i_min);
      in_bin.push_back(i_max);
    }
    std::sort(in_bin.begin(), in_bin.end());
    in_bin.erase(std::unique(in_bin.begin(), in_bin.end()), in_bin.end());
    keep.insert(keep.end(), in_bin.begin(), in_bin.end());
  }
  return keep;
}

std::string GnuplotQuote(const std::string& path) {
  std::string out = "'";
  for (char c : path) {
    if (c == '\'')
      out += "''";
    else
      out += c;
  }
  out += "'";
  return out;
}

}  // namespace digihyd
