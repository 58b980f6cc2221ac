#pragma once
// What every program of the stack does with a bad flag, key or file: exit with `status` and say so
// in one line on stderr that names the thing. And a program's argv on a test's own DDS domain.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "programs.hpp"

namespace trep::test_support {

inline int lines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

inline void expect_error(const ProgramResult& r, int status, const std::string& needle) {
  EXPECT_EQ(r.status, status) << r.out << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

// {build/<executable>, --domain, <domain>, flags...}
inline std::vector<std::string> program_argv(const std::string& executable, int domain, const std::vector<std::string>& flags) {
  std::vector<std::string> argv = {binary(executable), "--domain", std::to_string(domain)};
  argv.insert(argv.end(), flags.begin(), flags.end());
  return argv;
}

}  // namespace trep::test_support
