// The statistics and the cyclictest histogram parsing that trep_bench's figures rest on.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "bench_stats.hpp"
#include "circle_plan.hpp"
#include "cyclictest.hpp"

namespace {

using trep::bench::spread_of;
using trep::bench::summarize;

TEST(BenchStats, SpreadIsTheMedianWithMinAndMax) {
  const trep::bench::Spread odd = spread_of({5.0, 1.0, 3.0});
  EXPECT_EQ(odd.n, 3u);
  EXPECT_EQ(odd.median, 3.0);
  EXPECT_EQ(odd.min, 1.0);
  EXPECT_EQ(odd.max, 5.0);
  // An even count: the mean of the middle two (two repetitions of --quick).
  EXPECT_EQ(spread_of({4.0, 1.0, 2.0, 3.0}).median, 2.5);
  EXPECT_EQ(spread_of({7.0}).median, 7.0);
  EXPECT_TRUE(std::isnan(spread_of({}).median));
}

TEST(BenchStats, NearestRankPercentiles) {
  std::vector<double> values;
  for (int i = 100; i >= 1; --i) values.push_back(i);  // unsorted on purpose
  const trep::bench::Stats s = summarize(values);
  EXPECT_EQ(s.n, 100u);
  EXPECT_EQ(s.median, 50.0);
  EXPECT_EQ(s.p99, 99.0);
  EXPECT_EQ(s.max, 100.0);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_EQ(summarize({}).n, 0u);
}

TEST(Cyclictest, HistogramGivesPercentilesAndTheExactMax) {
  const std::string path = testing::TempDir() + "cyclictest_hist.txt";
  {
    std::ofstream out(path);
    out << "# Histogram\n000010 90\n000020 9\n000300 1\n# Total: 000000100\n# Max Latencies: 00345\n";
  }
  const auto p = trep::bench::read_cyclictest_histogram(path);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->p50, 10.0);
  EXPECT_EQ(p->p99, 20.0);
  EXPECT_EQ(p->max, 345.0);
  std::remove(path.c_str());
  EXPECT_FALSE(trep::bench::read_cyclictest_histogram(path).has_value()) << "a missing file has no histogram";
}

TEST(CirclePlan, CoversTheDurationInWholeCirclesAndAHold) {
  const trep::bench::CirclePlan plan = trep::bench::circle_plan(10);
  EXPECT_EQ(plan.circles, 4);
  EXPECT_EQ(plan.duration_s, 13.0);
  EXPECT_NE(plan.yaml.find("hold: {duration_s: 1.0}"), std::string::npos);
}

}  // namespace
