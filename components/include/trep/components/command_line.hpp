#pragma once
#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace trep {

// Parses the command line: nullopt to go on, else the exit code (0 after --help; 2 for a bad flag
// or value, reported as one line "<name>: error: <what>", as every other start-up error is).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv, const std::string& name);

// Checks of numeric flags, one per option: the text must be a whole number, finite and inside
// the range, else "--flag: expected a finite number in (0, 0.5] m, got -1". CLI11's own Range and
// PositiveNumber let "nan" through and print numeric_limits bounds in 300 digits.
CLI::Validator finite_in(double min, double max, const std::string& unit = "");  // [min, max]
CLI::Validator positive_up_to(double max, const std::string& unit = "");         // (0, max]
CLI::Validator integer_in(long min, long max);                                   // min..max
// "" for an IPv4 or IPv6 literal (e.g. 127.0.0.1, ::1), else what is wrong with it.
std::string ip_address_problem(const std::string& address);
// Whether `address` is an IPv4 literal (e.g. 10.0.0.1).
bool is_ipv4_address(const std::string& address);

// Bounds shared by flags and YAML keys of several programs (README, "Validation ranges").
inline constexpr double kMaxStartTimeoutS = 600;  // any wait for peers or a command
inline constexpr double kMaxRunS = 86400;         // one run's length or timeout
inline constexpr long kMaxReaders = 64;           // readers a writer waits for
inline constexpr double kMinRadiusM = 0.001;      // a circle's radius, before the model's reach check
inline constexpr double kMaxRadiusM = 0.5;

}  // namespace trep
