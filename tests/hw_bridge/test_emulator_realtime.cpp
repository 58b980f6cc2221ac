// trep_robot_emulator on the wall clock, driven by this test acting as the bridge: the watchdog in
// real time, and 200 us delay with 1 % loss each way. Runs alone (RUN_SERIAL): other tests' load
// would make the 1 ms periods late.
#include <gtest/gtest.h>

#include <cstdio>

#include "emulator_bridge.hpp"

using namespace trep::hw_bridge;
using namespace trep::hw_bridge::emulator_test;

TEST(RobotEmulator, WatchdogInRealTime) {
  // A longer watchdog than the shipped 10 periods, so a scheduling hiccup of this loaded 2-core
  // machine does not trip it before the bridge goes silent on purpose (the paced test checks N = 10).
  ts::TempDir dir;
  std::string text = ts::read_file(ts::source("hw_bridge/device.yaml"));
  text.replace(text.find("watchdog_periods: 10"), 20, "watchdog_periods: 40");
  text.replace(text.find("max_answer_age_periods: 3"), 25, "max_answer_age_periods: 16");
  ts::write_file(dir.file("device.yaml"), text);
  const std::uint64_t n = 40;
  TestBridge b({"--duration", "0.5", "--device", dir.file("device.yaml")});
  std::uint64_t last_answered = 0;
  b.serve(arming(b, [&](const SensorPacket& s) -> std::optional<CommandPacket> {
    if (s.seq > 200) return std::nullopt;
    last_answered = s.seq;
    return b.make(s, Vec3(0.1, 0.0, 0.0), kEnableAll);
  }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  const Log log = b.log();
  ASSERT_EQ(log.rows.size(), 500u);
  EXPECT_EQ(b.summary().at("watchdog_trips"), 1) << b.out();
  // The answer to packet 200 arrives in period 200 (or a little later): stopped N + 1 periods after.
  std::uint64_t first_stopped = 0;
  for (std::uint64_t seq = 1; seq <= 500 && first_stopped == 0; ++seq)
    if (log.at(seq - 1, "watchdog_tripped") == 1) first_stopped = seq;
  EXPECT_GE(first_stopped, last_answered + n + 1) << b.out();
  EXPECT_LE(first_stopped, last_answered + n + 3) << b.out();
  EXPECT_EQ(log.at(first_stopped - 2, "enable_bits"), kEnableAll);  // held until then
  for (std::uint64_t seq = first_stopped; seq <= 500; ++seq) {
    EXPECT_EQ(log.at(seq - 1, "enable_bits"), 0);
    EXPECT_EQ(log.vec(seq - 1, "dq_ref"), Vec3::Zero());
  }
}

TEST(RobotEmulator, RunsWithDelayAndLossAndCountsTheLosses) {
  TestBridge b({"--duration", "2", "--delay-us", "200", "--loss", "0.01"});
  std::uint64_t answers = 0;
  b.serve([&](const SensorPacket& s) {
    ++answers;
    // Re-arms after any stop, as a bridge would after a hiccup; the run must not need it.
    return b.make(s, Vec3(0.05, -0.05, 0.05), (s.amplifier_status & amp_status::kArmed) ? kEnableAll : 0);
  });
  ASSERT_EQ(b.finish(), 0) << b.err();
  const auto sum = b.summary();
  EXPECT_EQ(sum.at("periods"), 2000);
  EXPECT_GT(sum.at("sensor_lost"), 0);
  EXPECT_GT(sum.at("command_lost"), 0);
  EXPECT_EQ(sum.at("sensor_sent") + sum.at("sensor_lost"), 2000);
  // Loopback loses nothing itself: the gaps the bridge saw are the emulator's losses, exactly.
  EXPECT_EQ(b.sensors().guard().skipped(), sum.at("sensor_lost"));
  EXPECT_EQ(b.received().size(), sum.at("sensor_sent"));
  // Every answer was read (the last ones may still be in flight at the end), each counted once.
  EXPECT_LE(sum.at("command_received"), answers);
  EXPECT_GE(sum.at("command_received"), answers - 2);
  const double processed = sum.at("accepted") + sum.at("rejected") + sum.at("command_lost");
  // Commands received in the last delay before the end were never due (more on a late final tick).
  EXPECT_EQ(processed + sum.at("command_delayed_at_end") + sum.at("delay_overflow"), sum.at("command_received")) << b.out();
  // 1 % loss never silences 10 periods in a row; on an overloaded machine a stall might.
  EXPECT_LE(sum.at("watchdog_trips"), 1) << b.out();
  const Log log = b.log();
  std::size_t applied = 0;
  for (std::size_t i = 0; i < log.rows.size(); ++i) applied += log.at(i, "enable_bits") == kEnableAll;
  EXPECT_GT(applied, 1900u) << b.out();
  std::printf("%s", b.out().c_str());  // the step-time figures, for the record
}
