#pragma once
#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace trep {

// Parses the command line: nullopt to go on, else the exit code (0 after --help; 2 for a bad flag
// or value, reported as one line "<name>: error: <what>", as every other start-up error is).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv, const std::string& name);

}  // namespace trep
