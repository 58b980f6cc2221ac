#pragma once
// Statistics of the benchmarks: one distribution (nearest-rank percentiles), and one figure over
// repetitions (median with its min/max spread).
#include <cstddef>
#include <vector>

namespace trep::bench {

struct Stats {
  std::size_t n = 0;
  double mean = 0, median = 0, p99 = 0, max = 0;
};

// Nearest-rank percentiles; all zero for no values.
Stats summarize(std::vector<double> values);

// The p-quantile (0 < p <= 1) by nearest rank of `sorted` (ascending, not empty).
double nearest_rank(const std::vector<double>& sorted, double p);

struct Spread {
  std::size_t n = 0;
  double median = 0, min = 0, max = 0;  // NaN for no values
};

// Median (the mean of the middle two for an even count), min and max.
Spread spread_of(std::vector<double> values);

}  // namespace trep::bench
