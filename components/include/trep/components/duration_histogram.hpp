#pragma once
#include <chrono>
#include <cstdint>
#include <vector>

namespace trep {

// Durations in 1 us bins up to a bound (longer ones in the last bin), for median / p99 / max.
// Allocates once, at construction.
class DurationHistogram {
 public:
  explicit DurationHistogram(std::chrono::microseconds bound = std::chrono::microseconds(50000));
  void add(std::chrono::nanoseconds d) noexcept;
  std::uint64_t count() const { return count_; }
  double percentile_us(double p) const;  // p in [0, 1]; upper edge of the bin
  double max_us() const { return max_ns_ * 1e-3; }
  double mean_us() const { return count_ ? sum_ns_ * 1e-3 / count_ : 0.0; }

 private:
  std::vector<std::uint64_t> bins_;
  std::uint64_t count_ = 0;
  double sum_ns_ = 0, max_ns_ = 0;
};

}  // namespace trep
