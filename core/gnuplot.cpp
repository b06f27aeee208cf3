#include "core/gnuplot.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace digihyd {

bool GnuplotAvailable() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

bool RunGnuplot(const std::string& script, std::string* error) {
  if (!GnuplotAvailable()) {
    if (error) *error = "gnuplot not found on PATH";
    return false;
  }
  // gnuplot's messages (warnings too) go to a file, not to the caller's stdout or stderr; the
  // first one is the error reported on failure.
  char messages[] = "/tmp/digihyd-gnuplot-XXXXXX";
  const int fd = ::mkstemp(messages);
  if (fd < 0) {
    if (error) *error = "could not create a temporary file for gnuplot";
    return false;
  }
  ::close(fd);
  const std::string command = std::string("gnuplot >/dev/null 2>'") + messages + "'";
  std::FILE* pipe = popen(command.c_str(), "w");
  if (pipe == nullptr) {
    std::remove(messages);
    if (error) *error = "could not start gnuplot";
    return false;
  }
  std::fwrite(script.data(), 1, script.size(), pipe);
  const int status = pclose(pipe);
  std::string first_message;
  if (std::FILE* f = std::fopen(messages, "r")) {
    char line[512];
    while (first_message.empty() && std::fgets(line, sizeof line, f) != nullptr) {
      first_message = line;
      while (!first_message.empty() &&
             (first_message.back() == '\n' || first_message.back() == ' ')) {
        first_message.pop_back();
      }
      const std::size_t start = first_message.find_first_not_of(' ');
      first_message = start == std::string::npos ? "" : first_message.substr(start);
    }
    std::fclose(f);
  }
  std::remove(messages);
  if (status != 0) {
    if (error) {
      *error = "gnuplot exited with status " + std::to_string(status);
      if (!first_message.empty()) *error += " (" + first_message + ")";
    }
    return false;
  }
  return true;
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
