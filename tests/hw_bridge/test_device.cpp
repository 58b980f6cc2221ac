// DeviceConfig (every bad key named in one line), the counts <-> SI conversions, the bridge-side
// helpers (limits, tare, homing, e-stop latch) and the UDP endpoint on loopback.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <regex>

#include "../../bench/alloc_counter.hpp"
#include "../support/programs.hpp"
#include "trep/components/config.hpp"
#include "trep/hw_bridge/conversions.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/udp_link.hpp"

using namespace trep::hw_bridge;
using trep::model::Vec3;
namespace ts = trep::test_support;

namespace {

const std::string kDeviceFile = ts::source("hw_bridge/device.yaml");

trep::model::Limits model_limits() { return trep::model::load_model(TREP_MODEL_FILE).params.limits; }

DeviceConfig shipped() { return load_device_config(kDeviceFile, model_limits()); }

// The shipped file with one text replaced; the error of loading it ("" if it loads).
std::string error_with(const std::string& from, const std::string& to) {
  std::string text = ts::read_file(kDeviceFile);
  const auto at = text.find(from);
  if (at == std::string::npos) return "test bug: device.yaml has no '" + from + "'";
  text.replace(at, from.size(), to);
  try {
    parse_device_config(trep::config::Node::from_string(text, "device.yaml"), model_limits());
  } catch (const trep::config::ConfigError& e) {
    return e.what();
  }
  return "";
}

void expect_error(const std::string& from, const std::string& to, const std::string& needle) {
  const std::string e = error_with(from, to);
  EXPECT_NE(e.find(needle), std::string::npos) << "replacing '" << from << "' -> '" << to << "': " << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;  // one line
}

}  // namespace

TEST(DeviceConfig, ShippedFileHoldsTheEmulatedRobot) {
  const DeviceConfig c = shipped();
  EXPECT_EQ(c.robot.to_string(), "127.0.0.1:30500");
  EXPECT_EQ(c.bridge.to_string(), "127.0.0.1:30501");
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(c.encoder_counts_per_rad[j], 131072 / (2 * M_PI));
  EXPECT_DOUBLE_EQ(c.gauge_counts_per_m, 65536 / 0.02);  // 16 bit over +-10 mm
  EXPECT_EQ(c.gauge_adc_min_counts, -32768);
  EXPECT_EQ(c.gauge_adc_max_counts, 32767);
  EXPECT_NEAR(c.gauge_range_m(), 0.01, 1e-6);
  EXPECT_DOUBLE_EQ(c.base_x_max_m, 0.008);
  EXPECT_EQ(c.watchdog_periods, 10u);
  const auto limits = model_limits();  // the model's, as the file does not override them
  EXPECT_EQ(c.q_min_rad, limits.q_min_rad);
  EXPECT_EQ(c.q_max_rad, limits.q_max_rad);
  EXPECT_EQ(c.dq_max_rad_s, limits.dq_rad_s);
  EXPECT_TRUE(c.accelerometer);
}

TEST(DeviceConfig, EveryBadKeyIsNamedInOneLine) {
  expect_error("counts_per_m: 3276800", "counts_per_m: .nan", "device.yaml: gauge.counts_per_m: expected a finite number, got '.nan'");
  expect_error("counts_per_m: 3276800", "counts_per_m: 0", "gauge.counts_per_m: must be in [1,");
  expect_error("counts_per_m_s2: 1000", "counts_per_m_s2: .inf", "accelerometer.counts_per_m_s2: expected a finite number");
  expect_error("counts_per_rev: [131072, 131072, 131072]", "counts_per_rev: [131072, .nan, 131072]",
               "encoders.counts_per_rev[1]: expected a finite number");
  expect_error("counts_per_rev: [131072, 131072, 131072]", "counts_per_rev: [131072, 0, 131072]",
               "encoders.counts_per_rev[1]: must be in");
  expect_error("counts_per_rev: [131072, 131072, 131072]", "counts_per_rev: [131072, -5, 131072]",
               "encoders.counts_per_rev[1]: must be in");
  expect_error("counts_per_rev: [131072, 131072, 131072]", "counts_per_rev: [131072, 131072]",
               "encoders.counts_per_rev: expected a list of 3 numbers");
  expect_error("counts_per_rev: [131072, 131072, 131072]", "counts_per_rev: [131072, 1e12, 131072]",
               "encoders.counts_per_rev[1]: ");  // int32 overflow within the joint range
  expect_error("counts_per_rev:", "counts_per_rad: [1, 1, 1]\n  counts_per_rev:",
               "encoders: give exactly one of counts_per_rev and counts_per_rad");
  expect_error("zero_offset_counts: [1024, -2048, 512]", "zero_offset_counts: [1024, 2.5, 512]",
               "encoders.zero_offset_counts[1]: expected an integer");
  expect_error("base_x_max_m: 0.008", "base_x_max_m: -0.008", "limits.base_x_max_m: must be in (0, 0.05], got -0.008");
  expect_error("base_x_max_m: 0.008", "base_x_max_m: 0.012", "limits.base_x_max_m: 0.012 m is not inside the gauge's range");
  expect_error("base_x_max_m: 0.008", "base_x_max_m: 0.008\n  dq_rad_s: [6, -1, 6]", "limits.dq_rad_s: must be in (0, 100]");
  expect_error("base_x_max_m: 0.008", "base_x_max_m: 0.008\n  q_max_deg: [180, -160, 150]",
               "limits.q_max_deg: q_min_deg must be below q_max_deg");
  expect_error("base_x_max_m: 0.008", "base_x_max_m: 0.008\n  q_min_deg: [-400, 0, 0]", "limits.q_min_deg: must be within +-360 deg");
  expect_error("watchdog_periods: 10", "watchdog_periods: 0", "transport.watchdog_periods: must be an integer in [1, 1000], got 0");
  expect_error("max_answer_age_periods: 3", "max_answer_age_periods: 17", "transport.max_answer_age_periods: must be an integer in [1, 10]");
  expect_error("receive_timeout_s: 0.1", "receive_timeout_s: -1", "transport.receive_timeout_s: must be in");
  expect_error("robot: 127.0.0.1:30500", "robot: 127.0.0.1:0", "transport.robot: port 0 is not a fixed address");
  expect_error("robot: 127.0.0.1:30500", "robot: 127.0.0.1:99999", "transport.robot: expected HOST:PORT");
  expect_error("robot: 127.0.0.1:30500", "robot: 10.1.2.3:30500", "transport.robot: 10.1.2.3:30500 is not a loopback address");
  EXPECT_EQ(error_with("robot: 127.0.0.1:30500", "robot: 10.1.2.3:30500\n  allow_remote: true"), "");
  expect_error("adc_max_counts: 32767", "adc_max_counts: -40000", "gauge.adc_max_counts: must be an integer in");
  expect_error("present: true", "present: maybe", "accelerometer.present: expected true or false, got 'maybe'");
  expect_error("max_rate_rad_s: 0.2", "max_rate_rad_s: 7", "homing.max_rate_rad_s: must be in");  // above the rate limit
  expect_error("samples: 500", "samples: 0", "tare.samples: must be an integer in [1,");
}

TEST(DeviceConfig, UnknownDuplicateAndMissingKeys) {
  expect_error("  samples: 500", "  samples: 500\n  sample: 3", "tare.sample: unknown key (expected one of: samples)");
  expect_error("tare:", "taring:\n  x: 1\ntare:", "taring: unknown key");
  expect_error("  samples: 500", "  samples: 500\n  samples: 600", "tare.samples: duplicate key");
  expect_error("  offset_counts: 0              # the bridge", "  counts_per_m: 1\n  offset_counts: 0  #", "gauge.counts_per_m: duplicate key");
  expect_error("  gain_1_s: 2.0", "", "homing.gain_1_s: missing key");
  try {
    load_device_config("/nonexistent/device.yaml", model_limits());
    FAIL() << "no error for a missing file";
  } catch (const trep::config::ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/device.yaml: cannot open configuration file");
  }
}

TEST(Conversions, CountsToSiAndBackWithinOneQuantum) {
  const DeviceConfig c = shipped();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 5000; ++i) {
    SensorPacket p;
    p.seq = 1;
    Vec3 q;
    for (int j = 0; j < 3; ++j) {
      q[j] = c.q_min_rad[j] + u(rng) * (c.q_max_rad[j] - c.q_min_rad[j]);
      p.encoder_counts[j] = encoder_counts(q[j], j, c);
    }
    const double x = (2 * u(rng) - 1) * 0.0099;
    p.gauge_counts = gauge_counts(x, c.gauge_offset_counts, 0.0, c);
    p.flags = sensor_flag::kAccelerometer;
    const double a = (2 * u(rng) - 1) * 50;
    p.accel_counts = accel_counts(a, c);
    const Measurement m = measure(p, c);
    for (int j = 0; j < 3; ++j) EXPECT_LE(std::abs(m.q_rad[j] - q[j]), 0.5 / c.encoder_counts_per_rad[j] + 1e-15);
    EXPECT_LE(std::abs(m.base_x_m - x), 0.5 / c.gauge_counts_per_m + 1e-15);
    EXPECT_LE(std::abs(m.base_ddx_m_s2 - a), 0.5 / c.accel_counts_per_m_s2 + 1e-12);
    EXPECT_FALSE(m.gauge_saturated);
    // And counts -> SI -> counts is exact.
    for (int j = 0; j < 3; ++j) EXPECT_EQ(encoder_counts(m.q_rad[j], j, c), p.encoder_counts[j]);
    EXPECT_EQ(gauge_counts(m.base_x_m, c.gauge_offset_counts, 0.0, c), p.gauge_counts);
  }
}

TEST(Conversions, OffsetsAndTheRobotClock) {
  const DeviceConfig c = shipped();
  SensorPacket p;
  p.seq = 7;
  p.robot_time_ns = 1000041000000ull;
  p.encoder_counts = {1024, -2048, 512};  // the zero offsets: q = 0
  p.gauge_counts = 100;
  const Measurement m = measure(p, c);
  EXPECT_EQ(m.q_rad, Vec3::Zero());
  EXPECT_DOUBLE_EQ(m.robot_time_s, 1000.041);
  EXPECT_DOUBLE_EQ(m.base_x_m, 100 / c.gauge_counts_per_m);
  EXPECT_FALSE(m.has_base_ddx);
  DeviceConfig tared = c;
  tared.gauge_offset_counts = 100;
  EXPECT_DOUBLE_EQ(measure(p, tared).base_x_m, 0.0);
}

TEST(Conversions, GaugeSaturatesAtTheAdcEnds) {
  const DeviceConfig c = shipped();
  EXPECT_EQ(gauge_counts(0.05, 0, 0, c), 32767);
  EXPECT_EQ(gauge_counts(-0.05, 0, 0, c), -32768);
  EXPECT_EQ(gauge_counts(0.01, 0, 0, c), 32767);   // +10 mm is one count past the top
  EXPECT_EQ(gauge_counts(-0.01, 0, 0, c), -32768);
  EXPECT_EQ(gauge_counts(0.009, 1234, 0, c), static_cast<std::int32_t>(std::lround(0.009 * 3276800 + 1234)));
  EXPECT_EQ(gauge_counts(std::nan(""), 0, 0, c), -32768);
  SensorPacket p;
  p.seq = 1;
  p.gauge_counts = 32767;
  const Measurement m = measure(p, c);
  EXPECT_TRUE(m.gauge_saturated);
  EXPECT_EQ(limit_violations(m, c) & violation::kGaugeSaturated, violation::kGaugeSaturated);
  EXPECT_EQ(limit_violations(m, c) & violation::kBase, violation::kBase);  // 10 mm > 8 mm
}

TEST(Conversions, LimitViolations) {
  const DeviceConfig c = shipped();
  Measurement m;
  m.q_rad = Vec3(1.0, 0.0, 0.0);
  EXPECT_EQ(limit_violations(m, c), 0);
  m.q_rad[1] = c.q_max_rad[1] + 1e-6;
  m.base_x_m = -0.0081;
  EXPECT_EQ(limit_violations(m, c), violation::joint(1) | violation::kBase);
  m.q_rad[0] = std::nan("");
  EXPECT_NE(limit_violations(m, c) & violation::joint(0), 0);
}

TEST(Conversions, CommandsAreClampedToTheLimits) {
  const DeviceConfig c = shipped();
  Measurement m;
  m.seq = 42;
  m.robot_time_ns = 5;
  m.q_rad = Vec3(1.0, 0.0, 0.0);
  std::uint8_t limited = 0xFF;
  CommandPacket cmd = to_command(9, m, Vec3(0.5, -7.0, 100.0), kEnableAll, c, &limited);
  EXPECT_EQ(cmd.seq, 9u);
  EXPECT_EQ(cmd.answers_seq, 42u);
  EXPECT_EQ(cmd.answers_robot_time_ns, 5u);
  EXPECT_EQ(cmd.joint_rate_rad_s[0], 0.5);
  EXPECT_EQ(cmd.joint_rate_rad_s[1], -c.dq_max_rad_s[1]);
  EXPECT_EQ(cmd.joint_rate_rad_s[2], c.dq_max_rad_s[2]);
  EXPECT_EQ(cmd.enable_bits, kEnableAll);
  EXPECT_EQ(limited, 0b110);
  // At a joint limit only motion back into the range passes.
  m.q_rad = Vec3(c.q_max_rad[0], c.q_min_rad[1], 0.0);
  cmd = to_command(10, m, Vec3(0.1, -0.1, 0.1), kEnableAll, c, &limited);
  EXPECT_EQ(cmd.joint_rate_rad_s, (std::array<double, 3>{0.0, 0.0, 0.1}));
  EXPECT_EQ(limited, 0b011);
  cmd = to_command(11, m, Vec3(-0.1, 0.1, 0.0), kEnableAll, c, &limited);
  EXPECT_EQ(cmd.joint_rate_rad_s, (std::array<double, 3>{-0.1, 0.1, 0.0}));
  EXPECT_EQ(limited, 0);
  // A non-finite rate never reaches the wire: 0, and that joint disabled.
  cmd = to_command(12, m, Vec3(std::nan(""), 0.1, INFINITY), kEnableAll, c, &limited);
  EXPECT_EQ(cmd.joint_rate_rad_s, (std::array<double, 3>{0.0, 0.1, 0.0}));
  EXPECT_EQ(cmd.enable_bits, 0b010);
  EXPECT_EQ(limited, 0b101);
  CommandBytes b;
  encode(cmd, b);
  CommandPacket back;
  EXPECT_EQ(decode(b.data(), b.size(), back), PacketStatus::ok);
}

TEST(Tare, MeanOfTheReadingsAndSaturation) {
  const DeviceConfig c = shipped();
  GaugeTare tare(c.tare_samples);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0, 2.0);
  while (!tare.done()) tare.add(gauge_counts(0.0, 1234, noise(rng), c), c);
  EXPECT_NEAR(tare.offset_counts(), 1234, 0.5);
  EXPECT_NEAR(tare.noise_counts(), 2.0, 0.3);
  EXPECT_FALSE(tare.saturated());
  GaugeTare bad(3);
  bad.add(0, c);
  bad.add(32767, c);
  bad.add(0, c);
  EXPECT_TRUE(bad.done());
  EXPECT_TRUE(bad.saturated());
}

TEST(Homing, StraightSlowAndInsideTheLimits) {
  const DeviceConfig c = shipped();
  const double dt = 0.001;
  Vec3 q = Vec3(90, 0, 0) * M_PI / 180, rate = Vec3::Zero();
  const Vec3 start = q, target = Vec3(139.6, -111.2, 103.0) * M_PI / 180;
  int periods = 0;
  for (; periods < 200000 && !(homed(q, target, c) && rate.isZero()); ++periods) {
    const Vec3 next = homing_rates(q, target, rate, dt, c);
    EXPECT_LE(next.cwiseAbs().maxCoeff(), c.homing_max_rate_rad_s + 1e-12);
    EXPECT_LE((next - rate).cwiseAbs().maxCoeff(), c.homing_max_accel_rad_s2 * dt + 1e-12);
    rate = next;
    q += rate * dt;  // an ideal rate servo
    ASSERT_TRUE(within_joint_limits(q, c)) << periods;
    // On the line from start to target (within the deceleration's small bend).
    const Vec3 along = (target - start).normalized();
    EXPECT_LT(((q - start) - (q - start).dot(along) * along).norm(), 0.02) << periods;
  }
  EXPECT_TRUE(homed(q, target, c));
  // About the distance at the homing rate; well below 2x that.
  const double seconds = (target - start).cwiseAbs().maxCoeff() / c.homing_max_rate_rad_s;
  EXPECT_LT(periods * dt, 2 * seconds + 3);
}

TEST(EstopLatch, LatchesUntilAnExplicitResetWithTheRobotReleased) {
  EstopLatch latch;
  SensorPacket p;
  p.seq = 1;
  latch.update(p);
  EXPECT_FALSE(latch.latched());
  p.estop_pressed = true;
  latch.update(p);
  EXPECT_TRUE(latch.latched());
  p.estop_pressed = false;
  p.amplifier_status = amp_status::kEstopLatched;  // released, but the robot is not re-armed yet
  latch.update(p);
  EXPECT_TRUE(latch.latched());
  EXPECT_FALSE(latch.reset());
  p.amplifier_status = amp_status::kArmed;
  latch.update(p);
  EXPECT_TRUE(latch.latched());  // stays until reset
  EXPECT_TRUE(latch.reset());
  EXPECT_FALSE(latch.latched());
  latch.press();
  EXPECT_TRUE(latch.latched());
}

TEST(RealTime, ConversionsNeverAllocate) {
  const DeviceConfig c = shipped();
  SensorPacket p;
  p.seq = 1;
  p.flags = sensor_flag::kAccelerometer;
  GaugeTare tare(100);
  EstopLatch latch;
  const std::uint64_t before = trep::bench::allocation_count();
  Vec3 rate = Vec3::Zero();
  for (int i = 0; i < 1000; ++i) {
    p.gauge_counts = gauge_counts(1e-3 * i / 1000, 0, 0, c);
    p.accel_counts = accel_counts(0.1, c);
    const Measurement m = measure(p, c);
    (void)limit_violations(m, c);
    (void)to_command(i + 1, m, Vec3(0.1, 0.2, 0.3), kEnableAll, c);
    tare.add(p.gauge_counts, c);
    latch.update(p);
    rate = homing_rates(m.q_rad, Vec3(1, 0, 0), rate, 1e-3, c);
  }
  EXPECT_EQ(trep::bench::allocation_count() - before, 0u);
}

TEST(Endpoint, ParsesHostPortAndSaysWhatItGot) {
  EXPECT_EQ(parse_endpoint("127.0.0.1:30500").to_string(), "127.0.0.1:30500");
  EXPECT_EQ(parse_endpoint("localhost:1").to_string(), "127.0.0.1:1");
  EXPECT_TRUE(parse_endpoint("127.1.2.3:0").is_loopback());
  EXPECT_FALSE(parse_endpoint("10.0.0.1:5").is_loopback());
  for (const char* bad : {"", "127.0.0.1", "127.0.0.1:", ":80", "127.0.0.1:65536", "127.0.0.1:-1", "host:80",
                          "127.0.0.1:80x", "1.2.3:80"}) {
    try {
      parse_endpoint(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), std::string("expected HOST:PORT (e.g. 127.0.0.1:30500), got '") + bad + "'");
    }
  }
}

TEST(UdpLink, EphemeralPortsSendReceiveAndTimeouts) {
  UdpLink a(Endpoint{0x7F000001, 0}), b(Endpoint{0x7F000001, 0});
  EXPECT_NE(a.local().port, 0);
  EXPECT_NE(a.local().port, b.local().port);
  std::array<std::uint8_t, kMaxDatagramSize> buf{};
  Datagram dg;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(a.receive(buf.data(), buf.size(), dg, std::chrono::milliseconds(20)), ReceiveStatus::timeout);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(19));
  CommandBytes cmd{};
  cmd[0] = 0xAB;
  ASSERT_TRUE(b.send(a.local(), cmd.data(), cmd.size()));
  ASSERT_EQ(a.receive(buf.data(), buf.size(), dg, std::chrono::seconds(2)), ReceiveStatus::packet);
  EXPECT_EQ(dg.length, cmd.size());
  EXPECT_EQ(dg.from, b.local());
  EXPECT_EQ(buf[0], 0xAB);
  // Reply to the sender; an oversized datagram shows its full length.
  std::array<std::uint8_t, 1000> big{};
  ASSERT_TRUE(a.send(dg.from, big.data(), big.size()));
  ASSERT_EQ(b.receive(buf.data(), buf.size(), dg, std::chrono::seconds(2)), ReceiveStatus::packet);
  EXPECT_EQ(dg.length, 1000u);
  EXPECT_EQ(b.receive(buf.data(), buf.size(), dg, std::chrono::nanoseconds(0)), ReceiveStatus::timeout);
  // No allocation per packet.
  const std::uint64_t before = trep::bench::allocation_count();
  for (int i = 0; i < 100; ++i) {
    b.send(a.local(), cmd.data(), cmd.size());
    a.receive(buf.data(), buf.size(), dg, std::chrono::seconds(1));
  }
  EXPECT_EQ(trep::bench::allocation_count() - before, 0u);
}

TEST(UdpLink, OpenErrorsSayWhy) {
  UdpLink a(Endpoint{0x7F000001, 0});
  try {
    UdpLink clash(a.local());
    FAIL() << "bound a port twice";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "cannot bind UDP " + a.local().to_string() + ": Address already in use");
  }
  try {
    UdpLink remote(parse_endpoint("10.1.2.3:0"));
    FAIL() << "bound a remote address";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not a loopback address"), std::string::npos);
  }
}
