#pragma once
// What the study commands (envelope, sweep) share: the DIR.partial folder that holds the
// results while a study runs, the check that a leftover one is resumed, and the message of an
// interrupted study.

#include <string>

namespace digihyd {

// Writes `text` to `path`; throws InputError when it cannot.
void WriteTextFile(const std::string& path, const std::string& text);

// The finished output folder's sibling that holds the results while the study runs.
std::string PartialDir(const std::string& out_dir);

// Throws InputError when `partial` exists and the study is not resumed (`what`: "envelope
// run", "sweep").
void CheckNoLeftoverResults(const std::string& partial, bool resume, const std::string& what);

// Throws InputError when --settled asks for more cycles than --cycles runs.
void CheckSettledCycles(int settled_cycles, int cycles);

// The command line with --resume added (once).
std::string ResumeCommand(const std::string& command_line);

// Prints to stderr that the study `what` stopped with `done` of `total` `unit` finished,
// where the results are and the command that resumes it.
void ReportInterrupted(const std::string& what, int done, std::size_t total,
                       const std::string& unit, const std::string& partial,
                       const std::string& command_line);

}  // namespace digihyd
