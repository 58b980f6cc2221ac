#include <gtest/gtest.h>

#include "trep/components/duration_histogram.hpp"

using trep::DurationHistogram;

TEST(DurationHistogram, MedianAndP99) {
  DurationHistogram h(std::chrono::microseconds(1000));
  for (int i = 1; i <= 100; ++i) h.add(std::chrono::microseconds(i));
  EXPECT_DOUBLE_EQ(h.percentile_us(0.5), 51);   // upper edge of the 50 us bin
  EXPECT_DOUBLE_EQ(h.percentile_us(0.99), 100);
  EXPECT_DOUBLE_EQ(h.max_us(), 100);
  h.add(std::chrono::seconds(1));  // beyond the bound: the last bin, the max is exact
  EXPECT_DOUBLE_EQ(h.max_us(), 1e6);
  EXPECT_EQ(h.count(), 101u);
}
