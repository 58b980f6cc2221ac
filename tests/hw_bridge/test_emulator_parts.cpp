// The emulator's pieces without a process: the drive supervisor's stop, re-arm, watchdog and
// e-stop rules, the delay line, the histogram, the applied log and the emulator config.
#include <gtest/gtest.h>

#include <cmath>

#include "../support/programs.hpp"
#include "trep/components/config.hpp"
#include "trep/hw_bridge/emulator.hpp"

using namespace trep::hw_bridge;
using trep::model::Vec3;
namespace ts = trep::test_support;

namespace {

DeviceConfig device() {
  return load_device_config(ts::source("hw_bridge/device.yaml"), trep::model::load_model(TREP_MODEL_FILE).params.limits);
}

CommandPacket command(std::uint64_t seq, std::uint64_t answers, std::uint8_t enable, double rate = 0.5) {
  CommandPacket c;
  c.seq = seq;
  c.answers_seq = answers;
  c.joint_rate_rad_s = {rate, -rate, rate};
  c.enable_bits = enable;
  return c;
}

const Vec3 kInside(1.0, 0.0, 0.0);

// Runs periods 1..n of a bridge that answers each period with `enable` after arming.
struct Drive {
  DeviceConfig config = device();
  DriveSupervisor s{config};
  std::uint64_t period = 0, cmd_seq = 0;

  DriveSupervisor::Output step(bool answer, std::uint8_t enable, bool estop = false) {
    ++period;
    s.begin_period(estop, period);
    if (answer) s.command(command(++cmd_seq, period, enable));
    return s.output(kInside);
  }
};

}  // namespace

TEST(DriveSupervisor, StartsStoppedAndArmsOnADisabledAnswer) {
  Drive d;
  DriveSupervisor::Output out = d.step(true, kEnableAll);  // enabled before arming: not applied
  EXPECT_FALSE(d.s.armed());
  EXPECT_EQ(out.enabled, 0);
  EXPECT_EQ(out.dq_ref_rad_s, Vec3::Zero());
  out = d.step(true, 0);  // the arming answer
  EXPECT_TRUE(d.s.armed());
  EXPECT_EQ(out.enabled, 0);
  out = d.step(true, kEnableAll);
  EXPECT_EQ(out.enabled, kEnableAll);
  EXPECT_EQ(out.dq_ref_rad_s, Vec3(0.5, -0.5, 0.5));
  EXPECT_EQ(out.command_seq, d.cmd_seq);
  EXPECT_EQ(out.answers_seq, d.period);
  EXPECT_EQ(d.s.status(), amp_status::kArmed | amp_status::kEnabledMask);
}

TEST(DriveSupervisor, DisabledJointsGetZeroRate) {
  Drive d;
  d.step(true, 0);
  const DriveSupervisor::Output out = d.step(true, 0b101);
  EXPECT_EQ(out.enabled, 0b101);
  EXPECT_EQ(out.dq_ref_rad_s, Vec3(0.5, 0.0, 0.5));
  EXPECT_EQ(d.s.status() & amp_status::kEnabledMask, 0b101);
}

TEST(DriveSupervisor, WatchdogStopsWithinItsPeriodsAndLatches) {
  Drive d;
  d.step(true, 0);
  d.step(true, kEnableAll);
  const std::uint32_t n = d.config.watchdog_periods;
  // The last command answered packet 2: packets 3 .. 2 + n hold it, 3 + n stops.
  for (std::uint32_t i = 1; i <= n; ++i) {
    const auto out = d.step(false, 0);
    EXPECT_EQ(out.enabled, kEnableAll) << i;
    EXPECT_FALSE(d.s.watchdog_tripped()) << i;
  }
  auto out = d.step(false, 0);
  EXPECT_TRUE(d.s.watchdog_tripped());
  EXPECT_FALSE(d.s.armed());
  EXPECT_EQ(out.enabled, 0);
  EXPECT_EQ(out.dq_ref_rad_s, Vec3::Zero());
  EXPECT_EQ(d.s.watchdog_trips(), 1u);
  EXPECT_EQ(d.s.status() & amp_status::kWatchdogTripped, amp_status::kWatchdogTripped);
  // Enabled commands again do not restart the arm...
  const std::uint64_t trip_seq = d.period;
  out = d.step(true, kEnableAll);
  EXPECT_EQ(out.enabled, 0);
  EXPECT_TRUE(d.s.watchdog_tripped());
  // ...nor a disabled one that answers a packet from before the trip.
  d.s.command(command(++d.cmd_seq, trip_seq - 1, 0));
  EXPECT_FALSE(d.s.armed());
  // A disabled answer to a packet that reported the trip re-arms.
  out = d.step(true, 0);
  EXPECT_TRUE(d.s.armed());
  EXPECT_FALSE(d.s.watchdog_tripped());
  out = d.step(true, kEnableAll);
  EXPECT_EQ(out.enabled, kEnableAll);
}

TEST(DriveSupervisor, NoTripWhileStoppedAndOneMissDoesNotTrip) {
  Drive d;
  for (int i = 0; i < 50; ++i) d.step(false, 0);  // no bridge yet
  EXPECT_EQ(d.s.watchdog_trips(), 0u);
  d.step(true, 0);
  for (int i = 0; i < 100; ++i) d.step(i % 3 != 0, kEnableAll);  // every third answer lost
  EXPECT_EQ(d.s.watchdog_trips(), 0u);
  EXPECT_TRUE(d.s.armed());
}

TEST(DriveSupervisor, EstopLatchesUntilReleasedAndReArmed) {
  Drive d;
  d.step(true, 0);
  d.step(true, kEnableAll);
  auto out = d.step(true, kEnableAll, true);
  EXPECT_TRUE(d.s.estop_latched());
  EXPECT_EQ(out.enabled, 0);
  // A disabled answer while the button is still pressed does not re-arm.
  out = d.step(true, 0, true);
  EXPECT_FALSE(d.s.armed());
  // Released: still stopped; the re-arming answer must answer a packet showing the release.
  d.period++;
  d.s.begin_period(false, d.period);
  d.s.command(command(++d.cmd_seq, d.period - 1, 0));
  EXPECT_FALSE(d.s.armed());
  EXPECT_EQ(d.s.status() & amp_status::kEstopLatched, amp_status::kEstopLatched);
  d.s.command(command(++d.cmd_seq, d.period, 0));
  EXPECT_TRUE(d.s.armed());
  EXPECT_FALSE(d.s.estop_latched());
  out = d.step(true, kEnableAll);
  EXPECT_EQ(out.enabled, kEnableAll);
}

TEST(DriveSupervisor, RateClampAndJointLimits) {
  Drive d;
  d.step(true, 0);
  d.period++;
  d.s.begin_period(false, d.period);
  d.s.command(command(++d.cmd_seq, d.period, kEnableAll, 100.0));
  auto out = d.s.output(kInside);
  EXPECT_EQ(out.dq_ref_rad_s, Vec3(d.config.dq_max_rad_s[0], -d.config.dq_max_rad_s[1], d.config.dq_max_rad_s[2]));
  EXPECT_NE(d.s.status() & amp_status::kRateClamped, 0);
  d.s.command(command(++d.cmd_seq, d.period, kEnableAll, 0.5));
  out = d.s.output(Vec3(d.config.q_max_rad[0], d.config.q_min_rad[1], 0.0));
  EXPECT_EQ(out.dq_ref_rad_s, Vec3(0.0, 0.0, 0.5));  // joints 1 and 2 would leave their range
  EXPECT_NE(d.s.status() & amp_status::kJointLimit, 0);
  EXPECT_EQ(d.s.status() & amp_status::kRateClamped, 0);
}

TEST(DelayLine, ReleasesInOrderAtTheirTimeAndRefusesWhenFull) {
  DelayLine line;
  const std::uint8_t data[3] = {1, 2, 3};
  EXPECT_FALSE(line.next_release_ns());
  ASSERT_TRUE(line.push(100, data, 3, Endpoint{}));
  ASSERT_TRUE(line.push(200, data + 1, 2, Endpoint{}));
  EXPECT_EQ(line.due(99), nullptr);
  ASSERT_NE(line.due(100), nullptr);
  EXPECT_EQ(line.due(100)->bytes[0], 1);
  line.pop();
  EXPECT_EQ(*line.next_release_ns(), 200);
  EXPECT_EQ(line.due(150), nullptr);
  EXPECT_EQ(line.due(250)->length, 2u);
  line.pop();
  EXPECT_EQ(line.size(), 0u);
  for (std::size_t i = 0; i < DelayLine::kCapacity; ++i) ASSERT_TRUE(line.push(i, data, 3, Endpoint{}));
  EXPECT_FALSE(line.push(0, data, 3, Endpoint{}));
  std::array<std::uint8_t, 1000> big{};
  line.pop();
  ASSERT_TRUE(line.push(0, big.data(), big.size(), Endpoint{}));  // kept at full length for rejection
}

TEST(AppliedLog, WritesEveryLineWithItsHeader) {
  ts::TempDir dir;
  {
    AppliedLog log(dir.file("log.csv"), 7);
    for (std::uint64_t k = 1; k <= 100; ++k) {
      AppliedLog::Line l;
      l.seq = k;
      l.robot_time_ns = 1000000000000ull + k;
      l.dq_ref = Vec3(0.25, -0.5, 1.0 / 3.0);
      log.add(l);
    }
  }
  const std::string text = ts::read_file(dir.file("log.csv"));
  EXPECT_EQ(text.rfind(AppliedLog::header(), 0), 0u);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 101);
  EXPECT_NE(text.find("\n100,1000000000100,0,0,0,0,0,0,0,0.25,-0.5,0.3333333333333333,"), std::string::npos);
  EXPECT_THROW(AppliedLog("/nonexistent/dir/log.csv", 1), std::runtime_error);
}

TEST(EmulatorConfig, ShippedDefaultsAndBadKeys) {
  const EmulatorConfig c = load_emulator_config(ts::source("hw_bridge/emulator.yaml"));
  EXPECT_EQ(c.seed, 1u);
  EXPECT_EQ(c.gauge_noise_counts, 2.0);
  EXPECT_EQ(c.accel_noise_m_s2, 0.01);
  EXPECT_EQ(c.delay_s, 0.0);
  EXPECT_EQ(c.loss_probability, 0.0);
  EXPECT_EQ(c.robot_clock_start_s, 1000.0);
  EXPECT_NE(c.gauge_offset_counts, 0.0);  // taring must matter
  const std::string text = ts::read_file(ts::source("hw_bridge/emulator.yaml"));
  const auto error_with = [&](const std::string& from, const std::string& to) -> std::string {
    std::string t = text;
    t.replace(t.find(from), from.size(), to);
    try {
      parse_emulator_config(trep::config::Node::from_string(t, "emulator.yaml"));
    } catch (const trep::config::ConfigError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_with("loss_probability: 0.0", "loss_probability: 1.5").find("emulator.yaml: transport.loss_probability: must be in [0, 1], got 1.5"), std::string::npos);
  EXPECT_NE(error_with("noise_counts: 2.0", "noise_counts: .nan").find("gauge.noise_counts: expected a finite number"), std::string::npos);
  EXPECT_NE(error_with("delay_us: 0", "delay_us: -3").find("transport.delay_us: must be in"), std::string::npos);
  EXPECT_NE(error_with("seed: 1", "seed: 1\nsead: 2").find("sead: unknown key"), std::string::npos);
  EXPECT_NE(error_with("seed: 1", "seed: 1\nseed: 2").find("seed: duplicate key"), std::string::npos);
}
