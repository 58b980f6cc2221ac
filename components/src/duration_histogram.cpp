#include "trep/components/duration_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace trep {

DurationHistogram::DurationHistogram(std::chrono::microseconds bound)
    : bins_(static_cast<std::size_t>(std::max<std::int64_t>(bound.count(), 1)) + 1, 0) {}

void DurationHistogram::add(std::chrono::nanoseconds d) noexcept {
  const double ns = static_cast<double>(std::max<std::int64_t>(d.count(), 0));
  const std::size_t bin = std::min(static_cast<std::size_t>(ns / 1000.0), bins_.size() - 1);
  ++bins_[bin];
  ++count_;
  sum_ns_ += ns;
  max_ns_ = std::max(max_ns_, ns);
}

double DurationHistogram::percentile_us(double p) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(std::clamp(p, 0.0, 1.0) * count_));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= std::max<std::uint64_t>(rank, 1)) return std::min<double>(i + 1, max_us());
  }
  return max_us();
}

}  // namespace trep
