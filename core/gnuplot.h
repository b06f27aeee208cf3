#pragma once
// Plots through gnuplot (Debian gnuplot-nox), run as a separate process on a temporary script
// file. A missing gnuplot is not an error: callers report that plots were skipped. Scripts
// carry their data inline (gnuplot data blocks) and only the points that are drawn.

#include <cstdio>
#include <string>
#include <vector>

namespace digihyd {

// True if a `gnuplot` executable is on PATH.
bool GnuplotAvailable();

// One gnuplot run in the background: the constructor writes the script to a temporary file
// and starts gnuplot on it; Wait() collects the result. The caller can do other work (write
// the other outputs) meanwhile. The destructor waits if Wait() was not called.
class GnuplotRun {
 public:
  explicit GnuplotRun(const std::string& script);
  ~GnuplotRun();
  GnuplotRun(const GnuplotRun&) = delete;
  GnuplotRun& operator=(const GnuplotRun&) = delete;
  // Returns false and sets *error (exit status and gnuplot's last message) if gnuplot is
  // missing, could not be started or failed.
  bool Wait(std::string* error);

 private:
  std::string script_path_;
  std::FILE* pipe_ = nullptr;
  std::string error_;  // set when the run could not be started
  bool waited_ = false;
  bool ok_ = false;
};

// Runs `script` through gnuplot and waits for it (GnuplotRun).
bool RunGnuplot(const std::string& script, std::string* error);

// Samples worth drawing when n samples of several series (same length n, in drawing order) go
// onto a plot about bins/2 pixels wide: per bin of consecutive samples its first and last
// sample and the smallest and largest value of every series (NaN ignored), in order. A line
// through them covers the same pixels as the line through every sample. All of 0 .. n-1 when
// n <= 4 * bins.
std::vector<std::size_t> EnvelopeSampleIndices(const std::vector<const double*>& series,
                                               std::size_t n, std::size_t bins);

// Quotes a path for a gnuplot string literal.
std::string GnuplotQuote(const std::string& path);

}  // namespace digihyd
