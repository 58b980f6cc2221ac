// trep_robot_emulator as a process, driven by this test acting as the bridge over UDP with the
// protocol library, in paced mode: stepping, enable, watchdog, e-stop, corrupted commands,
// tare and homing, clean stops and bad input. Every test ends its process (ChildProcess) and its
// files (TempDir); ports are ephemeral.
#include <gtest/gtest.h>
#include <signal.h>

#include <thread>

#include "emulator_bridge.hpp"

using namespace trep::hw_bridge;
using namespace trep::hw_bridge::emulator_test;

TEST(RobotEmulator, PacedStepsExactlyOnCommandsAndLogsTheAppliedRates) {
  std::string first_log;
  for (int run = 0; run < 2; ++run) {
    TestBridge b({"--paced", "--duration", "0.3"});
    std::map<std::uint64_t, CommandPacket> sent;
    b.serve(arming(b, [&](const SensorPacket& s) -> std::optional<CommandPacket> {
      const CommandPacket c = b.make(s, rate_for(s.seq), kEnableAll);
      sent[s.seq] = c;
      return c;
    }));
    ASSERT_EQ(b.finish(), 0) << b.err();
    const Log log = b.log();
    ASSERT_EQ(log.rows.size(), 300u);
    ASSERT_EQ(b.received().size(), 300u);
    for (std::size_t i = 0; i < log.rows.size(); ++i) {
      const std::uint64_t seq = i + 1;
      const SensorPacket& s = b.received()[i];
      EXPECT_EQ(s.seq, seq);
      EXPECT_TRUE(s.paced());
      EXPECT_EQ(s.robot_time_ns, 1000000000000ull + i * 1000000ull);  // the robot clock does not start at 0
      EXPECT_EQ(log.at(i, "seq"), seq);
      if (seq == 1) {
        EXPECT_EQ(log.at(i, "enable_bits"), 0);  // the arming answer
        continue;
      }
      // Period k applies exactly the command answering sensor packet k.
      const CommandPacket& c = sent.at(seq);
      EXPECT_EQ(log.at(i, "command_seq"), c.seq);
      EXPECT_EQ(log.at(i, "answers_seq"), seq);
      EXPECT_EQ(log.at(i, "enable_bits"), kEnableAll);
      EXPECT_EQ(log.vec(i, "dq_ref"), Vec3(c.joint_rate_rad_s[0], c.joint_rate_rad_s[1], c.joint_rate_rad_s[2]));
      EXPECT_EQ(s.last_command_seq, seq == 2 ? 1 : sent.at(seq - 1).seq);  // 1: the arming answer
      // The encoders report the logged angles to one count; the gauge the base plus its offset.
      const Measurement m = measure(s, device());
      for (int j = 0; j < 3; ++j)
        EXPECT_LE(std::abs(m.q_rad[j] - log.at(i, "q" + std::to_string(j))), 0.5 / device().encoder_counts_per_rad[j]);
    }
    // The rate servo follows: the joints moved by about the commanded rates.
    const Vec3 dq_end = log.vec(299, "dq");
    EXPECT_LT((dq_end - log.vec(298, "dq_ref")).norm(), 0.02) << dq_end.transpose();
    EXPECT_GT((log.vec(299, "q") - log.vec(0, "q")).norm(), 1e-3);
    const auto sum = b.summary();
    EXPECT_EQ(sum.at("periods"), 300);
    EXPECT_EQ(sum.at("accepted"), 300);
    EXPECT_EQ(sum.at("rejected"), 0);
    EXPECT_EQ(sum.at("paced_timeouts"), 0);
    EXPECT_EQ(sum.at("watchdog_trips"), 0);
    // Paced runs are deterministic: the same log twice.
    if (run == 0) {
      first_log = b.log_text();
    } else {
      EXPECT_EQ(b.log_text(), first_log);
    }
  }
}

TEST(RobotEmulator, GaugeNoiseAndOffsetAsDocumented) {
  TestBridge b({"--paced", "--duration", "0.5"});
  b.serve([&](const SensorPacket& s) { return b.make(s, Vec3::Zero(), 0); });  // disabled: the base rests
  ASSERT_EQ(b.finish(), 0) << b.err();
  GaugeTare tare(500);
  for (const SensorPacket& s : b.received()) tare.add(s.gauge_counts, device());
  ASSERT_TRUE(tare.done());
  EXPECT_NEAR(tare.offset_counts(), 1234, 0.5);  // emulator.yaml's true offset
  EXPECT_NEAR(tare.noise_counts(), 2.0, 0.25);   // sigma 2 counts
  for (const SensorPacket& s : b.received()) {
    EXPECT_TRUE(s.has_accelerometer());
    EXPECT_LT(std::abs(measure(s, device()).base_ddx_m_s2), 0.06);  // at rest: noise of sigma 0.01 only
  }
}

TEST(RobotEmulator, DisabledJointsDoNotMove) {
  TestBridge b({"--paced", "--duration", "0.2"});
  b.serve(arming(b, [&](const SensorPacket& s) {
    return b.make(s, Vec3(0.5, 0.5, 0.5), s.seq <= 100 ? 0 : 0b010);  // all off, then joint 2 only
  }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  const Log log = b.log();
  ASSERT_EQ(log.rows.size(), 200u);
  const Vec3 q0 = log.vec(0, "q");
  for (std::size_t i = 0; i < 100; ++i) {
    EXPECT_EQ(log.vec(i, "dq_ref"), Vec3::Zero()) << i;
    EXPECT_EQ(log.at(i, "enable_bits"), 0);
    EXPECT_LT((log.vec(i, "q") - q0).norm(), 1e-9) << i;
  }
  for (std::size_t i = 100; i < 200; ++i) {
    EXPECT_EQ(log.vec(i, "dq_ref"), Vec3(0, 0.5, 0)) << i;
    EXPECT_EQ(log.at(i, "enable_bits"), 0b010);
  }
  EXPECT_GT(std::abs(log.at(199, "q1") - q0[1]), 0.02);  // joint 2 moved
  EXPECT_LT(std::abs(log.at(199, "dq0")), 0.02);         // joints 1, 3 held near zero rate by their servo
  EXPECT_LT(std::abs(log.at(199, "dq2")), 0.02);
}

TEST(RobotEmulator, WatchdogStopsWhenTheBridgeGoesSilentAndStaysStopped) {
  // Answers 1..50, silent 51..70, then enabled commands (ignored), a disabled one, enabled again.
  TestBridge b({"--paced", "--duration", "0.12"});
  constexpr std::uint64_t kLast = 50, kSilentUntil = 70, kReArm = 80;
  const std::uint64_t n = device().watchdog_periods;
  b.serve(arming(b, [&](const SensorPacket& s) -> std::optional<CommandPacket> {
    if (s.seq > kLast && s.seq <= kSilentUntil) return std::nullopt;
    return b.make(s, Vec3(0.1, 0.1, 0.1), s.seq == kReArm ? 0 : kEnableAll);
  }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  const Log log = b.log();
  ASSERT_EQ(log.rows.size(), 120u);
  for (std::uint64_t seq = kLast + 1; seq <= kLast + n; ++seq) {  // held for N periods
    EXPECT_EQ(log.at(seq - 1, "enable_bits"), kEnableAll) << seq;
    EXPECT_EQ(log.at(seq - 1, "watchdog_tripped"), 0) << seq;
  }
  for (std::uint64_t seq = kLast + n + 1; seq < kReArm; ++seq) {  // stopped from N + 1 on, until re-armed
    EXPECT_EQ(log.at(seq - 1, "enable_bits"), 0) << seq;
    EXPECT_EQ(log.vec(seq - 1, "dq_ref"), Vec3::Zero()) << seq;
    EXPECT_EQ(log.at(seq - 1, "watchdog_tripped"), 1) << seq;
    const SensorPacket& s = b.received()[seq - 1];
    EXPECT_NE(s.amplifier_status & amp_status::kWatchdogTripped, 0) << seq;
    EXPECT_EQ(s.amplifier_status & amp_status::kArmed, 0) << seq;
  }
  EXPECT_EQ(log.at(kReArm - 1, "armed"), 1);
  EXPECT_EQ(log.at(kReArm - 1, "enable_bits"), 0);
  EXPECT_EQ(log.at(kReArm, "enable_bits"), kEnableAll);
  EXPECT_EQ(log.at(kReArm, "watchdog_tripped"), 0);
  const auto sum = b.summary();
  EXPECT_EQ(sum.at("watchdog_trips"), 1);
  EXPECT_EQ(sum.at("paced_timeouts"), kSilentUntil - kLast);
}

TEST(RobotEmulator, EstopBySignalLatchesAndIsReported) {
  TestBridge b({"--paced"});  // until stopped
  std::uint64_t pressed_at = 0, seen_pressed = 0, released_at = 0, seen_released = 0, rearm_at = 0;
  b.serve(arming(b, [&](const SensorPacket& s) -> std::optional<CommandPacket> {
    if (s.seq == 100) {
      b.process().send_signal(SIGUSR1);
      pressed_at = s.seq;
    }
    if (s.estop_pressed && seen_pressed == 0) seen_pressed = s.seq;
    if (seen_pressed != 0 && released_at == 0 && s.seq >= seen_pressed + 20) {
      b.process().send_signal(SIGUSR2);
      released_at = s.seq;
    }
    if (released_at != 0 && !s.estop_pressed && seen_released == 0) seen_released = s.seq;
    if (seen_released != 0 && s.seq == seen_released + 10) rearm_at = s.seq;
    if (rearm_at != 0 && s.seq == rearm_at + 20) b.process().send_signal(SIGTERM);  // Ctrl-C-like stop
    return b.make(s, Vec3(0.1, 0.1, 0.1), s.seq == rearm_at ? 0 : kEnableAll);
  }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  ASSERT_NE(seen_pressed, 0u);
  ASSERT_NE(seen_released, 0u);
  ASSERT_NE(rearm_at, 0u);
  EXPECT_LT(seen_pressed - pressed_at, 50u);  // the signal reached it within a few periods
  const Log log = b.log();
  ASSERT_GE(log.rows.size(), rearm_at + 1);
  for (std::uint64_t seq = seen_pressed; seq < rearm_at; ++seq) {
    const SensorPacket& s = b.received()[seq - 1];
    EXPECT_EQ(s.estop_pressed, seq < seen_released) << seq;
    EXPECT_NE(s.amplifier_status & amp_status::kEstopLatched, 0) << seq;  // latched after release too
    EXPECT_EQ(log.at(seq - 1, "enable_bits"), 0) << seq;
    EXPECT_EQ(log.vec(seq - 1, "dq_ref"), Vec3::Zero()) << seq;
  }
  EXPECT_EQ(log.at(rearm_at, "enable_bits"), kEnableAll);  // re-armed by the disabled answer
  EXPECT_EQ(b.summary().at("estop_presses"), 1);
  EXPECT_EQ(log.rows.size(), b.summary().at("periods"));  // nothing lost on SIGTERM
}

TEST(RobotEmulator, EstopAtATimeIsDeterministic) {
  TestBridge b({"--paced", "--duration", "0.1", "--estop-at", "0.05"});
  b.serve(arming(b, [&](const SensorPacket& s) { return b.make(s, Vec3(0.1, 0, 0), kEnableAll); }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  for (const SensorPacket& s : b.received()) EXPECT_EQ(s.estop_pressed, s.seq >= 51) << s.seq;
  const Log log = b.log();
  EXPECT_EQ(log.at(49, "enable_bits"), kEnableAll);
  EXPECT_EQ(log.at(50, "enable_bits"), 0);
  EXPECT_EQ(log.at(50, "estop"), 1);
}

TEST(RobotEmulator, CorruptedCommandsAreCountedAndNeverApplied) {
  TestBridge b({"--paced", "--duration", "0.2"});
  UdpLink stranger(Endpoint{0x7F000001, 0});
  std::map<std::string, int> sent;  // per class
  const Vec3 evil(3.0, -3.0, 3.0), good(0.01, 0.01, 0.01);
  b.set_next_seq(2);
  b.serve([&](const SensorPacket& s) -> std::optional<CommandPacket> {
    if (s.seq == 1) return b.make(s, Vec3::Zero(), 0);  // arm
    // Valid commands take even seqs 2k; a bad one that passes the sequence rule takes 2k - 1.
    const std::uint64_t good_seq = 2 * s.seq;
    b.set_next_seq(good_seq - 1);
    CommandPacket bad = b.make(s, evil, kEnableAll);
    CommandBytes bytes;
    encode(bad, bytes);
    const auto recrc = [&] {
      const std::uint32_t crc = crc32_ieee(bytes.data(), 60);
      for (int i = 0; i < 4; ++i) bytes[60 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
    };
    std::size_t len = bytes.size();
    switch (s.seq % 10) {
      case 0: bytes[20] ^= 0x10; sent["bad_crc"]++; break;
      case 1: bytes[4] = 2; recrc(); sent["wrong_version"]++; break;
      case 2: { const double nan = std::nan(""); std::uint64_t bits; std::memcpy(&bits, &nan, 8);
                for (int i = 0; i < 8; ++i) bytes[40 + i] = static_cast<std::uint8_t>(bits >> (8 * i));
                recrc(); sent["non_finite"]++; break; }
      case 3: len = 40; sent["wrong_length"]++; break;
      case 4: bytes[0] = 'X'; sent["bad_magic"]++; break;
      case 5: bytes[56] = 0x0F; recrc(); sent["bad_field"]++; break;
      case 6: { CommandPacket late = bad; late.answers_seq = s.seq - 1; late.answers_robot_time_ns -= 1000000;
                encode(late, bytes); sent["late_answer"]++; break; }
      case 7: { CommandPacket future = bad; future.answers_seq = s.seq + 1; encode(future, bytes);
                sent["unknown_answer"]++; break; }
      case 8: { CommandPacket old = b.make(s, evil, kEnableAll); old.seq = good_seq - 2;  // replays the last good seq
                encode(old, bytes); sent["replayed"]++; break; }
      case 9: stranger.send(b.robot(), bytes.data(), bytes.size()); sent["wrong_source"]++; len = 0; break;
    }
    if (len > 0) b.send_bytes(bytes.data(), len);
    b.set_next_seq(good_seq);
    return b.make(s, good, kEnableAll);
  });
  ASSERT_EQ(b.finish(), 0) << b.err();
  const Log log = b.log();
  ASSERT_EQ(log.rows.size(), 200u);
  for (std::size_t i = 1; i < log.rows.size(); ++i) {
    EXPECT_EQ(log.vec(i, "dq_ref"), good) << i;  // never the evil rates
    EXPECT_EQ(log.at(i, "command_seq"), 2 * (i + 1)) << i;
  }
  const auto sum = b.summary();
  int total = 0;
  for (const auto& [name, count] : sent) {
    EXPECT_EQ(sum.count(name) ? sum.at(name) : 0, count) << name;
    total += count;
  }
  EXPECT_EQ(sum.at("accepted"), 200);
  EXPECT_EQ(sum.at("rejected"), total);
  EXPECT_EQ(b.received().back().rejected_commands, total - 1);  // the last period's bad one came after it
}

TEST(RobotEmulator, TareAndHomeThroughTheLibrary) {
  // The bridge's start: arm, tare the gauge at rest, home to the model's q0 from elsewhere.
  TestBridge b({"--paced", "--initial-q-deg", "120,-90,80"});
  DeviceConfig config = device();
  GaugeTare tare(config.tare_samples);
  const Vec3 target = model().initial_state.q;
  Vec3 rate = Vec3::Zero();
  bool homed_once = false;
  double max_base_m = 0;
  std::uint64_t homing_periods = 0;
  b.serve(arming(b, [&](const SensorPacket& s) -> std::optional<CommandPacket> {
    if (!tare.done()) {
      tare.add(s.gauge_counts, config);
      if (tare.done()) config.gauge_offset_counts = tare.offset_counts();
      return b.make(s, Vec3::Zero(), 0);
    }
    const Measurement m = measure(s, config);
    EXPECT_EQ(limit_violations(m, config), 0) << s.seq;
    max_base_m = std::max(max_base_m, std::abs(m.base_x_m));
    if (!homed_once && homed(m.q_rad, target, config) && rate.isZero()) {
      homed_once = true;
      b.process().send_signal(SIGINT);
    }
    ++homing_periods;
    rate = homing_rates(m.q_rad, target, rate, model().control_period_s, config);
    return to_command(b.take_seq(), m, rate, kEnableAll, config);
  }));
  ASSERT_EQ(b.finish(), 0) << b.err();
  EXPECT_TRUE(homed_once);
  EXPECT_FALSE(tare.saturated());
  EXPECT_NEAR(config.gauge_offset_counts, 1234, 0.5);
  EXPECT_LT(max_base_m, 0.5e-3);  // slow homing barely moves the base
  const Log log = b.log();
  const Vec3 q_end = log.vec(log.rows.size() - 1, "q");
  EXPECT_LT((q_end - target).cwiseAbs().maxCoeff(), config.homing_tolerance_rad + 1e-4);
  std::printf("homing took %llu periods\n", static_cast<unsigned long long>(homing_periods));
}

TEST(RobotEmulator, CtrlCWhileWaitingForASilentBridge) {
  TestBridge b({"--paced"});
  ASSERT_TRUE(b.receive());  // it runs, and waits for an answer that never comes
  std::this_thread::sleep_for(milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  b.process().send_signal(SIGINT);
  EXPECT_EQ(b.finish(milliseconds(5000)), 0) << b.err();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(1000));
  const Log log = b.log();
  EXPECT_EQ(log.rows.size(), b.summary().at("periods"));
  EXPECT_GE(log.rows.size(), 2u);  // paced timeouts of 0.1 s still step
}

TEST(RobotEmulator, HelpAndBadInputEndInOneLine) {
  const std::string exe = ts::binary("hw_bridge/trep_robot_emulator");
  const ts::ProgramResult help = ts::run_program({exe, "--help"});
  EXPECT_EQ(help.status, 0);
  for (const char* flag : {"--paced", "--duration", "--bridge", "--port", "--config", "--model", "--log",
                           "--initial-q-deg", "--estop-at", "--delay-us", "--loss", "--seed", "--device"})
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  const auto one_line = [](const ts::ProgramResult& r, const std::string& needle) {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  };
  one_line(ts::run_program({exe, "--no-such-flag"}), "trep_robot_emulator: error:");
  one_line(ts::run_program({exe, "--loss", "2"}), "--loss");
  one_line(ts::run_program({exe, "--bridge", "nowhere"}), "--bridge: expected HOST:PORT");
  ts::TempDir dir;
  std::string text = ts::read_file(ts::source("hw_bridge/device.yaml"));
  text.replace(text.find("counts_per_m: 3276800"), 21, "counts_per_m: .nan");
  ts::write_file(dir.file("device.yaml"), text);
  one_line(ts::run_program({exe, "--device", dir.file("device.yaml"), "--port", "0"}),
           "gauge.counts_per_m: expected a finite number, got '.nan'");
  one_line(ts::run_program({exe, "--config", dir.file("missing.yaml")}), "missing.yaml: cannot open configuration file");
  UdpLink taken(Endpoint{0x7F000001, 0});
  one_line(ts::run_program({exe, "--port", std::to_string(taken.local().port)}), "Address already in use");
}
