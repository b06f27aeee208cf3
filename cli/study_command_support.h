#pragma once
// What the study commands (envelope, size) share: the DIR.partial folder that holds a running
// study's results next to the output folder, the resume hint, and writing a text output.

#include <string>

namespace digihyd {

// Writes `text` to `path`; throws InputError when it cannot.
void WriteTextFile(const std::string& path, const std::string& text);

// The finished output folder's sibling that holds the results while the study runs.
std::string StudyPartialDir(const std::string& out_dir);

// The command line with --resume added (once).
std::string StudyResumeHint(const std::string& command_line);

}  // namespace digihyd
