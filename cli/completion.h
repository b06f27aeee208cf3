#pragma once
// `digihyd completion bash`: a bash completion script generated from the program's own CLI11
// definition (subcommands, their flags and options, the values of options with a fixed set of
// choices; file names for text values), so it cannot drift from the program. The build writes
// it to <build>/cli/digihyd.bash and the install puts it in share/bash-completion/completions.

#include <string>

#include <CLI/CLI.hpp>

namespace digihyd {

std::string BashCompletion(const CLI::App& app);

}  // namespace digihyd
