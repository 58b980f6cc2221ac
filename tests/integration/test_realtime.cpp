// The real-time clock mode: the plant steps on the wall clock; a late command is counted and the
// previous one held. Runs alone (RUN_SERIAL) so that other tests' load does not make it late.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <regex>

#include "../support/programs.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {
constexpr int kDomainRealtime = 73;
}  // namespace

TEST(ScenarioGraph, RealtimeClockRunsOnTheWallClock) {
  const auto t0 = std::chrono::steady_clock::now();
  const ScenarioRun run = run_scenario(kDomainRealtime, {"--clock", "realtime", "--law", "pivs"});
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(run.result.status, 0) << run.result.err;
  EXPECT_GE(wall_s, 4.0) << "4 s of plant time cannot take less wall time in real time";
  const std::regex late_re("late commands (\\d+)");
  std::smatch late;
  ASSERT_TRUE(std::regex_search(run.result.err, late, late_re)) << run.result.err;
  // Late commands are held, not fatal; on a loaded 2-core machine a few may happen.
  EXPECT_LT(std::stoi(late[1]), 400) << "more than 10 % of the periods missed their deadline";
  const json pivs = json::parse(run.metrics_text).at("pivs");
  EXPECT_LT(pivs.at("hold_rms_base_x_m").get<double>(), 2e-4);
  EXPECT_TRUE(processes_on_domain(kDomainRealtime).empty());
}
