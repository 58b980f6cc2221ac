#pragma once
// cyclictest (Debian rt-tests), the machine's own timer-latency floor, for the real-time benches.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace trep::bench {

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
  nlohmann::json to_json() const { return {{"p50", p50}, {"p99", p99}, {"max", max}}; }
};

inline constexpr const char* kCyclictest = "/usr/bin/cyclictest";
inline constexpr int kCyclictestPriority = 90;

// One SCHED_FIFO thread (priority 90), memory locked, a 1 ms interval for `loops` loops, its
// histogram (µs bins up to 20 ms) written to `histfile`.
std::vector<std::string> cyclictest_argv(long loops, const std::string& histfile);

// cyclictest's --histfile: "bin count" lines in microseconds, "# Max Latencies: N" for the exact maximum.
std::optional<Percentiles> read_cyclictest_histogram(const std::string& path);

}  // namespace trep::bench
