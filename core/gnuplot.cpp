#include "core/gnuplot.h"

#include <cstdio>
#include <cstdlib>

namespace digihyd {

bool GnuplotAvailable() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

bool RunGnuplot(const std::string& script, std::string* error) {
  if (!GnuplotAvailable()) {
    if (error) *error = "gnuplot not found on PATH";
    return false;
  }
  std::FILE* pipe = popen("gnuplot 2>&1 >/dev/null", "w");
  if (pipe == nullptr) {
    if (error) *error = "could not start gnuplot";
    return false;
  }
  std::fwrite(script.data(), 1, script.size(), pipe);
  const int status = pclose(pipe);
  if (status != 0) {
    if (error) *error = "gnuplot exited with status " + std::to_string(status);
    return false;
  }
  return true;
}

std::string GnuplotQuote(const std::string& path) {
  std::string out = "'";
  for (char c : path) {
    if (c == '\'') out += "''";
    else out += c;
  }
  out += "'";
  return out;
}

}  // namespace digihyd
