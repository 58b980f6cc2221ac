#include "cyclictest.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <utility>

namespace trep::bench {

std::vector<std::string> cyclictest_argv(long loops, const std::string& histfile) {
  return {kCyclictest, "-m", "-q", "-p", std::to_string(kCyclictestPriority), "-i", "1000", "-l", std::to_string(loops),
          "-h", "20000", "--histfile=" + histfile};
}

std::optional<Percentiles> read_cyclictest_histogram(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::pair<long, long>> bins;
  long total = 0, max_us = -1;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# Max Latencies:", 0) == 0) max_us = std::stol(line.substr(16));
    if (line.empty() || line[0] == '#') continue;
    long bin = 0, count = 0;
    if (std::sscanf(line.c_str(), "%ld %ld", &bin, &count) == 2 && count > 0) {
      bins.emplace_back(bin, count);
      total += count;
    }
  }
  if (total == 0 || max_us < 0) return std::nullopt;
  auto percentile = [&](double p) {
    const long rank = std::max<long>(1, static_cast<long>(std::ceil(p * static_cast<double>(total))));
    long seen = 0;
    for (const auto& [bin, count] : bins) {
      seen += count;
      if (seen >= rank) return static_cast<double>(bin);
    }
    return static_cast<double>(max_us);
  };
  return Percentiles{percentile(0.5), percentile(0.99), static_cast<double>(max_us)};
}

}  // namespace trep::bench
