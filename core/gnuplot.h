#pragma once
// Plots through gnuplot (Debian gnuplot-nox), run as a separate process. A missing gnuplot is
// not an error: callers report that plots were skipped.

#include <string>

namespace digihyd {

// True if a `gnuplot` executable is on PATH.
bool GnuplotAvailable();

// Runs `script` through gnuplot. Returns false and sets *error if gnuplot is missing or fails.
bool RunGnuplot(const std::string& script, std::string* error);

// Quotes a path for a gnuplot string literal.
std::string GnuplotQuote(const std::string& path);

}  // namespace digihyd
