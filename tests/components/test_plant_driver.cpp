// The plant seam's driver and command gate, in process, with a fake backend, a fake clock and a
// scripted controller: deadline, hold, watchdog, stale and out-of-order commands, run end.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <thread>
#include <vector>

#include "../support/test_model.hpp"
#include "trep/plant/command_gate.hpp"
#include "trep/plant/driver.hpp"

using namespace trep;
using namespace trep::plant;
using model::Vec3;
using namespace std::chrono_literals;

namespace {

constexpr double kPeriodS = 1e-3;

const model::ModelParams& params() { return test_support::trep_model().params; }

Command torque(double value) {
  Command c;
  c.tau_nm = Vec3::Constant(value);
  return c;
}

Command rate(double value) {
  Command c;
  c.mode = CommandMode::Velocity;
  c.dq_ref_rad_s = Vec3::Constant(value);
  return c;
}

// A plant whose joint rates integrate the commanded torque (or follow the rate), on a stamp that
// starts at an arbitrary robot time; records what it was told to apply.
class FakeBackend : public Backend {
 public:
  explicit FakeBackend(Capabilities caps, double t0_s = 1000.0) : caps_(caps), stamp_s_(t0_s) {}
  Capabilities capabilities() const override { return caps_; }
  Status configure() override { return Status::Ok; }
  Status activate() override { return Status::Ok; }
  Status read(Sample& out) override {
    if (fail_read_at_ >= 0 && static_cast<int>(applied.size()) == fail_read_at_) return Status::Error;
    out.stamp_s = stamp_s_;
    out.state.dq = dq_;
    return Status::Ok;
  }
  Status write(const Command& command) override {
    pending_ = command;
    return Status::Ok;
  }
  Status advance() override {
    applied.push_back(pending_);
    dq_ = pending_.mode == CommandMode::Velocity ? pending_.dq_ref_rad_s : Vec3(dq_ + pending_.tau_nm * kPeriodS);
    stamp_s_ += kPeriodS;
    return Status::Ok;
  }
  Status deactivate() override { return Status::Ok; }
  std::string last_error() const override { return "fake failure"; }

  std::vector<Command> applied;
  int fail_read_at_ = -1;

 private:
  Capabilities caps_;
  double stamp_s_;
  Vec3 dq_ = Vec3::Zero();
  Command pending_;
};

Capabilities sim_caps() { return {true, false, true, true}; }
Capabilities robot_caps() { return {false, true, false, true}; }

class RecordingSink : public StateSink {
 public:
  bool publish(const StateReport& r) override {
    reports.push_back(r);
    return !refuse;
  }
  std::vector<StateReport> reports;
  bool refuse = false;
};

class FakeClock : public Clock {
 public:
  time_point now() const override { return t_; }
  void sleep_until(time_point t) override {
    if (t > t_) t_ = t;
  }
  void advance(std::chrono::nanoseconds d) { t_ += d; }

 private:
  time_point t_{std::chrono::seconds(100)};
};

// A controller on the fake clock: answers period k after delay(k) (never when negative), with
// command(k); extra commands with other seqs can be queued as if they were in flight.
class ScriptedInbox : public CommandInbox {
 public:
  using Delay = std::function<std::chrono::microseconds(std::uint64_t)>;
  using Answer = std::function<Command(std::uint64_t)>;
  ScriptedInbox(FakeClock& clock, Delay delay, Answer answer) : clock_(clock), delay_(delay), answer_(answer) {}
  void expect(std::uint64_t seq) override { expected_ = seq; }
  bool wait_for(std::uint64_t seq, Clock::time_point deadline, Command& out) override {
    EXPECT_EQ(seq, expected_);
    const auto delay = delay_(seq);
    if (delay.count() >= 0 && clock_.now() + delay <= deadline) {
      clock_.advance(delay);
      out = answer_(seq);
      return true;
    }
    clock_.sleep_until(deadline);
    return false;
  }

 private:
  FakeClock& clock_;
  Delay delay_;
  Answer answer_;
  std::uint64_t expected_ = ~0ull;
};

DriverOptions lockstep(double command_timeout_s, double duration_s = 0) {
  DriverOptions o;
  o.period_s = kPeriodS;
  o.command_timeout_s = command_timeout_s;
  o.duration_s = duration_s;
  return o;
}

DriverOptions realtime(double duration_s, int watchdog = 10) {
  DriverOptions o;
  o.clock = ClockMode::Realtime;
  o.period_s = kPeriodS;
  o.duration_s = duration_s;
  o.watchdog_periods = watchdog;
  return o;
}

}  // namespace

TEST(CommandGate, HoldsTheFreshCommandAndThePreviousOneWhenLate) {
  CommandGate gate(params(), sim_caps(), 3, CommandMode::Torque);
  const model::RobotState rest;
  const Command a = torque(0.5);
  EXPECT_EQ(gate.decide(&a, rest).tau_nm, a.tau_nm);
  EXPECT_EQ(gate.decide(nullptr, rest).tau_nm, a.tau_nm) << "a late period holds the previous command";
  EXPECT_EQ(gate.decide(nullptr, rest).tau_nm, a.tau_nm);
  EXPECT_EQ(gate.counters().late, 2u);
  EXPECT_FALSE(gate.stopped());
  const Command b = torque(-0.25);
  EXPECT_EQ(gate.decide(&b, rest).tau_nm, b.tau_nm);
  EXPECT_EQ(gate.consecutive_late(), 0u);
  EXPECT_EQ(gate.counters().max_late_burst, 2u);
}

TEST(CommandGate, WatchdogLatchesTheSafeCommandAfterItsPeriods) {
  CommandGate gate(params(), sim_caps(), 3, CommandMode::Torque);
  model::RobotState moving;
  moving.dq = Vec3(1.0, -2.0, 0.5);
  const Command a = torque(1.0);
  gate.decide(&a, moving);
  gate.decide(nullptr, moving);
  gate.decide(nullptr, moving);
  EXPECT_FALSE(gate.stopped());
  const Command& third = gate.decide(nullptr, moving);
  ASSERT_TRUE(gate.stopped());
  EXPECT_EQ(gate.stop_reason(), StopReason::Watchdog);
  EXPECT_EQ(third.mode, CommandMode::Torque);
  EXPECT_EQ(third.tau_nm, model::safe_stop_torque(params(), moving.dq)) << "zero torque plus joint damping";
  // Latched: a fresh command does not resume the motion; only reset() does, and then the next fresh one.
  EXPECT_EQ(gate.decide(&a, moving).tau_nm, model::safe_stop_torque(params(), moving.dq));
  gate.reset();
  EXPECT_FALSE(gate.stopped());
  EXPECT_EQ(gate.decide(&a, moving).tau_nm, a.tau_nm);
}

TEST(CommandGate, SkippedPeriodsCountForTheWatchdog) {
  CommandGate gate(params(), robot_caps(), 10, CommandMode::Velocity);
  const model::RobotState rest;
  const Command a = rate(0.3);
  gate.decide(&a, rest);
  gate.decide(nullptr, rest, 4);  // 3 packets skipped and this one late: 4 periods on the held command
  EXPECT_EQ(gate.consecutive_late(), 4u);
  gate.decide(&a, rest, 3);  // a fresh answer, but 2 more periods went by without one
  EXPECT_EQ(gate.counters().late, 6u);
  EXPECT_EQ(gate.counters().max_late_burst, 6u);
  EXPECT_FALSE(gate.stopped());
  EXPECT_EQ(gate.consecutive_late(), 0u);
  gate.decide(nullptr, rest, 10);
  EXPECT_TRUE(gate.stopped()) << "10 robot periods without a fresh command, however few decisions";
}

TEST(CommandGate, VelocityModeSafeStopIsZeroRate) {
  CommandGate gate(params(), robot_caps(), 2, CommandMode::Velocity);
  const model::RobotState rest;
  const Command a = rate(0.3);
  gate.decide(&a, rest);
  gate.decide(nullptr, rest);
  const Command& stop = gate.decide(nullptr, rest);
  EXPECT_TRUE(gate.stopped());
  EXPECT_EQ(stop.mode, CommandMode::Velocity);
  EXPECT_EQ(stop.dq_ref_rad_s, Vec3::Zero());
}

TEST(CommandGate, WatchdogIsArmedByTheFirstUsableCommand) {
  CommandGate gate(params(), sim_caps(), 2, CommandMode::Torque);
  model::RobotState moving;
  moving.dq = Vec3(0.2, 0, 0);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(gate.decide(nullptr, moving).tau_nm, model::safe_stop_torque(params(), moving.dq))
        << "before any command the plant holds the safe command";
  EXPECT_FALSE(gate.stopped()) << "the watchdog only arms once a controller has answered";
  EXPECT_EQ(gate.counters().late, 5u);
  EXPECT_EQ(gate.counters().late_before_first, 5u);
  EXPECT_EQ(gate.counters().max_late_burst, 0u) << "start-up lateness is not a burst the watchdog sees";
}

// A controller that never answers in time (a link slower than the period) is a fault, once the
// start-up allowance is used up; a first answer within it arms the ordinary watchdog instead.
TEST(CommandGate, NoAnswerInTimeSinceTheStartIsAStartupWatchdogStop) {
  CommandGate gate(params(), sim_caps(), 2, CommandMode::Torque);
  const model::RobotState rest;
  const std::uint64_t allowance = CommandGate::kStartupAllowance * 2;
  for (std::uint64_t k = 1; k < allowance; ++k) gate.decide(nullptr, rest);
  EXPECT_FALSE(gate.stopped()) << "still within the allowance";
  gate.decide(nullptr, rest);
  EXPECT_EQ(gate.stop_reason(), StopReason::StartupWatchdog);
  EXPECT_STREQ(to_string(gate.stop_reason()), "watchdog: no usable answer since the start");

  CommandGate answered(params(), sim_caps(), 2, CommandMode::Torque);
  Command command;
  command.tau_nm = Vec3(0.1, 0, 0);
  for (std::uint64_t k = 1; k < allowance; ++k) answered.decide(nullptr, rest);
  answered.decide(&command, rest);
  EXPECT_FALSE(answered.stopped()) << "the first answer came within the allowance";
  answered.decide(nullptr, rest);
  answered.decide(nullptr, rest);
  EXPECT_EQ(answered.stop_reason(), StopReason::Watchdog) << "then 2 late periods are the ordinary watchdog's";

  CommandGate off(params(), sim_caps(), 0, CommandMode::Torque);
  for (std::uint64_t k = 0; k < 10 * allowance; ++k) off.decide(nullptr, rest);
  EXPECT_FALSE(off.stopped()) << "watchdog_periods 0 disables both";
}

TEST(CommandGate, NonFiniteCommandsAreRejectedNeverApplied) {
  CommandGate gate(params(), sim_caps(), 0, CommandMode::Torque);
  const model::RobotState rest;
  const Command good = torque(0.1);
  gate.decide(&good, rest);
  for (double bad : {NAN, INFINITY, -INFINITY}) {
    Command c = torque(0.1);
    c.tau_nm[1] = bad;
    EXPECT_EQ(gate.decide(&c, rest).tau_nm, good.tau_nm);
    Command v = rate(0.1);
    v.dq_ref_rad_s[2] = bad;
    EXPECT_EQ(gate.decide(&v, rest).tau_nm, good.tau_nm);
  }
  EXPECT_EQ(gate.counters().rejected_nonfinite, 6u);
  EXPECT_FALSE(gate.stopped()) << "watchdog_periods 0 disables the watchdog";
}

TEST(CommandGate, AModeThePlantCannotTakeIsASafeStop) {
  CommandGate gate(params(), robot_caps(), 10, CommandMode::Velocity);
  const model::RobotState rest;
  const Command a = rate(0.2);
  gate.decide(&a, rest);
  const Command t = torque(1.0);
  const Command& applied = gate.decide(&t, rest);
  EXPECT_TRUE(gate.stopped());
  EXPECT_EQ(gate.stop_reason(), StopReason::UnsupportedMode);
  EXPECT_EQ(applied.mode, CommandMode::Velocity);
  EXPECT_EQ(applied.dq_ref_rad_s, Vec3::Zero());
  EXPECT_EQ(gate.counters().rejected_mode, 1u);
}

TEST(PeriodicDriver, RealtimeOnTimeAnswersAreAppliedInOrderUntilTheDuration) {
  FakeBackend backend(sim_caps());
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(0.05), sink);
  FakeClock clock;
  ScriptedInbox inbox(clock, [](std::uint64_t) { return 100us; }, [](std::uint64_t k) { return torque(0.01 * k); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.periods, 50u);
  ASSERT_EQ(backend.applied.size(), 50u);
  ASSERT_EQ(sink.reports.size(), 50u) << "the state at the end itself is not published";
  for (std::size_t k = 0; k < 50; ++k) {
    EXPECT_EQ(sink.reports[k].seq, k);
    EXPECT_DOUBLE_EQ(backend.applied[k].tau_nm[0], 0.01 * k);
  }
  EXPECT_EQ(r.gate.late, 0u);
  EXPECT_EQ(r.stop, StopReason::None);
  EXPECT_NEAR(r.wall_s, 0.05, 1e-9) << "paced by the clock: one period per tick";
}

TEST(PeriodicDriver, RealtimeLateAnswerIsCountedAndThePreviousCommandHeld) {
  FakeBackend backend(sim_caps());
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(0.01), sink);
  FakeClock clock;
  // Period 4 answers after 0.9 ms (deadline 0.8 ms); period 5 at 0.79 ms (in time).
  ScriptedInbox inbox(clock, [](std::uint64_t k) { return k == 4 ? 900us : k == 5 ? 790us : 50us; },
                      [](std::uint64_t k) { return torque(static_cast<double>(k)); });
  const RunReport r = driver.run_realtime(clock, inbox);
  ASSERT_EQ(backend.applied.size(), 10u);
  EXPECT_EQ(backend.applied[4].tau_nm, backend.applied[3].tau_nm) << "late: the previous command is held";
  EXPECT_EQ(backend.applied[5].tau_nm, Vec3::Constant(5.0));
  EXPECT_EQ(r.gate.late, 1u);
  EXPECT_EQ(sink.reports[5].late_commands, 1u) << "the state reports the late count";
}

TEST(PeriodicDriver, RealtimeWatchdogAppliesTheSafeCommandWithinItsPeriodsAfterTheControllerDies) {
  FakeBackend backend(sim_caps());
  RecordingSink sink;
  constexpr int kWatchdog = 10;
  PeriodicDriver driver(backend, params(), realtime(0.1, kWatchdog), sink);
  FakeClock clock;
  constexpr std::uint64_t kLastAnswer = 30;  // the controller is killed after answering state 30
  ScriptedInbox inbox(clock, [](std::uint64_t k) { return k <= kLastAnswer ? 100us : -1us; },
                      [](std::uint64_t) { return torque(2.0); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_EQ(r.stop, StopReason::Watchdog);
  EXPECT_EQ(r.stop_seq, kLastAnswer + kWatchdog);
  for (std::size_t k = kLastAnswer + 1; k < kLastAnswer + kWatchdog; ++k)
    EXPECT_EQ(backend.applied[k].tau_nm, Vec3::Constant(2.0)) << "held until the watchdog, period " << k;
  for (std::size_t k = kLastAnswer + kWatchdog; k < backend.applied.size(); ++k) {
    EXPECT_LE(backend.applied[k].tau_nm.cwiseAbs().maxCoeff(),
              model::kSafeStopDamping_n_m_s_rad * (2.0 * (kLastAnswer + kWatchdog) * kPeriodS) + 1e-12)
        << "safe stop (damping only) from period " << k;
    EXPECT_LT(backend.applied[k].tau_nm[0], 0) << "the damping opposes the motion";
  }
  EXPECT_TRUE(sink.reports[kLastAnswer + kWatchdog + 1].safe_stop);
  EXPECT_FALSE(sink.reports[kLastAnswer + kWatchdog].safe_stop);
  EXPECT_TRUE(r.completed) << "a safe stop keeps the plant stepping (and reporting) to the end";
}

TEST(PeriodicDriver, RealtimeAfterAStallTheScheduleRestartsInsteadOfRushing) {
  FakeBackend backend(sim_caps());
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(0.02), sink);
  FakeClock clock;
  std::vector<Clock::time_point> published;
  // The machine stalls for 30 ms during period 5.
  ScriptedInbox inbox(clock, [&](std::uint64_t k) {
        published.push_back(clock.now());
        if (k == 5) clock.advance(std::chrono::milliseconds(30));
        return 100us;
      },
      [](std::uint64_t) { return torque(0.0); });
  const RunReport r = driver.run_realtime(clock, inbox);
  ASSERT_EQ(published.size(), 20u);
  EXPECT_EQ(r.schedule_slips, 1u);
  for (std::size_t k = 7; k < published.size(); ++k)
    EXPECT_EQ(published[k] - published[k - 1], std::chrono::milliseconds(1)) << "one period per tick again, period " << k;
  EXPECT_EQ(r.gate.late, 1u) << "only the period of the stall: the ones after it are not rushed";
}

TEST(PeriodicDriver, RealtimeRequestedStopLatches) {
  FakeBackend backend(robot_caps());
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(0.02), sink);
  FakeClock clock;
  ScriptedInbox inbox(clock, [&](std::uint64_t k) {
        if (k == 5) driver.request_stop();
        return 50us;
      },
      [](std::uint64_t) { return rate(0.4); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_EQ(r.stop, StopReason::Requested);
  EXPECT_EQ(r.stop_seq, 5u);
  for (std::size_t k = 5; k < backend.applied.size(); ++k) EXPECT_EQ(backend.applied[k].dq_ref_rad_s, Vec3::Zero());
}

TEST(PeriodicDriver, RealtimeEndsAtTheRunEndOnThePlantsOwnClock) {
  FakeBackend backend(sim_caps(), 12345.0);
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(0.0), sink);
  FakeClock clock;
  // The plan arrives during period 3, anchored at state 0's stamp, 20 periods long.
  ScriptedInbox inbox(clock, [&](std::uint64_t k) {
        if (k == 3) driver.set_run_end(12345.0 + 0.020);
        return 10us;
      },
      [](std::uint64_t) { return torque(0.0); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.periods, 20u);
  EXPECT_EQ(sink.reports.back().seq, 19u);
}

TEST(PeriodicDriver, RealtimeBackendFailureIsAFaultNotAHang) {
  FakeBackend backend(robot_caps());
  backend.fail_read_at_ = 7;
  RecordingSink sink;
  PeriodicDriver driver(backend, params(), realtime(1.0), sink);
  FakeClock clock;
  ScriptedInbox inbox(clock, [](std::uint64_t) { return 10us; }, [](std::uint64_t) { return rate(0.1); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_FALSE(r.completed);
  EXPECT_EQ(r.periods, 7u);
  EXPECT_NE(r.fault.find("fake failure"), std::string::npos) << r.fault;
}

TEST(PeriodicDriver, FailedStateWritesAreCountedAndSurvived) {
  FakeBackend backend(sim_caps());
  RecordingSink sink;
  sink.refuse = true;
  PeriodicDriver driver(backend, params(), realtime(0.005), sink);
  FakeClock clock;
  ScriptedInbox inbox(clock, [](std::uint64_t) { return 10us; }, [](std::uint64_t) { return torque(0.0); });
  const RunReport r = driver.run_realtime(clock, inbox);
  EXPECT_TRUE(r.completed);
  EXPECT_EQ(r.publish_failures, 5u);
}

// A controller (and trajectory) answering inside the state's write, as Fast DDS's intra-process
// delivery calls their listeners in the writer's thread (a composed deployment): the answer goes
// into the mailbox during publish(); the loop must neither deadlock nor re-enter.
class AnsweringSink : public StateSink {
 public:
  AnsweringSink(Mailbox& mailbox, PeriodicDriver*& driver) : mailbox_(mailbox), driver_(driver) {}
  bool publish(const StateReport& r) override {
    reports.push_back(r);
    if (r.seq == 0) {
      mailbox_.put(1, torque(9.0));  // not published yet: cannot be an answer
      driver_->set_run_end(0.004);   // the plan, anchored at state 0
    }
    if (r.seq == 1) {
      mailbox_.put(0, torque(9.0));  // stale (a repeated answer to state 0)
      mailbox_.put(7, torque(9.0));  // out of order (no such state yet)
    }
    mailbox_.put(r.seq, torque(r.seq + 1.0));
    return true;
  }
  std::vector<StateReport> reports;

 private:
  Mailbox& mailbox_;
  PeriodicDriver*& driver_;
};

TEST(PeriodicDriver, LockstepStepsOnlyOnTheAnswerToTheCurrentStateEvenInsideTheStatesWrite) {
  FakeBackend backend(sim_caps(), 0.0);
  Mailbox mailbox;
  PeriodicDriver* self = nullptr;
  AnsweringSink sink(mailbox, self);
  PeriodicDriver driver(backend, params(), lockstep(2), sink);
  self = &driver;
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_TRUE(r.completed) << r.fault;
  EXPECT_EQ(r.periods, 4u);
  ASSERT_EQ(sink.reports.size(), 4u) << "states 0..3; the state at the end itself is not published";
  ASSERT_EQ(backend.applied.size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(backend.applied[k].tau_nm, Vec3::Constant(k + 1.0));
  EXPECT_EQ(mailbox.stale(), 1u);
  EXPECT_EQ(mailbox.unexpected(), 2u);
}

TEST(PeriodicDriver, LockstepWaitsForThePlanThenForEachAnswerFromAnotherThread) {
  FakeBackend backend(sim_caps(), 0.0);
  RecordingSink sink;
  Mailbox mailbox;
  PeriodicDriver driver(backend, params(), lockstep(5), sink);
  std::thread controller([&] {
    // As a DDS listener thread would: the answers, and the plan's end only after state 0's answer.
    std::this_thread::sleep_for(20ms);
    mailbox.put(0, torque(1.0));
    std::this_thread::sleep_for(20ms);
    EXPECT_EQ(backend.applied.size(), 1u);
    EXPECT_EQ(sink.reports.size(), 1u) << "the run's end is not known yet: state 1 waits for it";
    driver.set_run_end(0.003);
    for (std::uint64_t k = 1; k < 3; ++k) {
      std::this_thread::sleep_for(5ms);
      mailbox.put(k, torque(k + 1.0));
    }
  });
  const RunReport r = driver.run_lockstep(mailbox);
  controller.join();
  EXPECT_TRUE(r.completed) << r.fault;
  ASSERT_EQ(backend.applied.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(backend.applied[k].tau_nm, Vec3::Constant(k + 1.0));
  EXPECT_EQ(sink.reports.size(), 3u);
}

TEST(PeriodicDriver, LockstepStallIsAFault) {
  FakeBackend backend(sim_caps(), 0.0);
  RecordingSink sink;
  Mailbox mailbox;
  PeriodicDriver driver(backend, params(), lockstep(0.1, 1.0), sink);
  mailbox.put(0, torque(0.0));
  const auto t0 = std::chrono::steady_clock::now();
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_EQ(r.periods, 1u);
  EXPECT_NE(r.fault.find("no command answering state 1"), std::string::npos) << r.fault;
}

// A best-effort loop: the first copy of some states (or of their answers) never arrives; the
// controller answers every copy it gets, a repeated one with the same command.
class LossySink : public StateSink {
 public:
  LossySink(Mailbox& mailbox, std::vector<std::uint64_t> lost) : mailbox_(mailbox), lost_(std::move(lost)) {}
  bool publish(const StateReport& r) override {
    reports.push_back(r);
    const auto lost = std::find(lost_.begin(), lost_.end(), r.seq);
    if (lost != lost_.end()) {
      lost_.erase(lost);
      return true;
    }
    mailbox_.put(r.seq, torque(r.seq + 1.0));
    return true;
  }
  std::vector<StateReport> reports;

 private:
  Mailbox& mailbox_;
  std::vector<std::uint64_t> lost_;
};

TEST(PeriodicDriver, LockstepResendsAStateWhoseAnswerDidNotComeAndStepsOnceOnIt) {
  FakeBackend backend(sim_caps(), 0.0);
  Mailbox mailbox;
  LossySink sink(mailbox, {2, 4, 4});  // state 4 is lost twice
  DriverOptions options = lockstep(5.0, 0.006);
  options.resend_after_s = 0.005;
  PeriodicDriver driver(backend, params(), options, sink);
  const auto t0 = std::chrono::steady_clock::now();
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s) << "each resend comes after 5 ms, not after the stall";
  EXPECT_TRUE(r.completed) << r.fault;
  EXPECT_EQ(r.resent_states, 3u);
  ASSERT_EQ(backend.applied.size(), 6u) << "one step per period, however many copies went out";
  for (int k = 0; k < 6; ++k) EXPECT_EQ(backend.applied[k].tau_nm, Vec3::Constant(k + 1.0));
  std::vector<std::uint64_t> seqs;
  for (const StateReport& report : sink.reports) seqs.push_back(report.seq);
  EXPECT_EQ(seqs, (std::vector<std::uint64_t>{0, 1, 2, 2, 3, 4, 4, 4, 5}));
  EXPECT_EQ(sink.reports[2].sample.stamp_s, sink.reports[3].sample.stamp_s) << "a resent state is the same state";
  EXPECT_NE(r.summary(kPeriodS).find("resent states 3"), std::string::npos) << r.summary(kPeriodS);
}

TEST(PeriodicDriver, LockstepWithoutResendALostStateIsAStall) {
  FakeBackend backend(sim_caps(), 0.0);
  Mailbox mailbox;
  LossySink sink(mailbox, {2});
  PeriodicDriver driver(backend, params(), lockstep(0.2, 0.006), sink);
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_EQ(r.periods, 2u);
  EXPECT_EQ(r.resent_states, 0u);
  EXPECT_NE(r.fault.find("no command answering state 2"), std::string::npos) << r.fault;
}

TEST(PeriodicDriver, ALockstepStallWhoseStatesNeverLeftSaysSo) {
  FakeBackend backend(sim_caps(), 0.0);
  RecordingSink sink;
  sink.refuse = true;  // a full writer history: every write fails after its blocking time
  Mailbox mailbox;
  DriverOptions options = lockstep(0.2);
  options.resend_after_s = 0.05;
  PeriodicDriver driver(backend, params(), options, sink);
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_GE(r.resent_states, 2u);
  EXPECT_EQ(r.publish_failures, r.resent_states + 1);
  EXPECT_NE(r.fault.find("no command answering state 0"), std::string::npos) << r.fault;
  EXPECT_NE(r.fault.find("state writes failed: a reader stopped acknowledging"), std::string::npos) << r.fault;
}

TEST(PeriodicDriver, ANegativeOrNonFiniteResendDelayIsRefused) {
  FakeBackend backend(sim_caps(), 0.0);
  RecordingSink sink;
  for (const double bad : {-1.0, std::nan(""), static_cast<double>(INFINITY)}) {
    DriverOptions options = lockstep(1.0);
    options.resend_after_s = bad;
    EXPECT_THROW(PeriodicDriver(backend, params(), options, sink), std::invalid_argument) << bad;
  }
}

TEST(PeriodicDriver, LockstepWithoutAPlanIsAFault) {
  FakeBackend backend(sim_caps(), 0.0);
  RecordingSink sink;
  Mailbox mailbox;
  PeriodicDriver driver(backend, params(), lockstep(0.1), sink);
  mailbox.put(0, torque(0.0));
  const RunReport r = driver.run_lockstep(mailbox);
  EXPECT_EQ(sink.reports.size(), 1u);
  EXPECT_NE(r.fault.find("no trajectory plan"), std::string::npos) << r.fault;
}

TEST(PeriodicDriver, LockstepNeedsABackendThatCanStep) {
  FakeBackend backend(robot_caps());
  RecordingSink sink;
  EXPECT_THROW(PeriodicDriver(backend, params(), DriverOptions{}, sink), std::invalid_argument);
}

TEST(Mailbox, KeepsOnlyTheAnswerToTheAwaitedPeriod) {
  Mailbox box;
  box.expect(5);
  box.put(4, torque(1.0));  // stale
  box.put(6, torque(1.0));  // not published yet
  Command out;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(box.wait_for(5, t0 + 20ms, out));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 20ms);
  std::thread answer([&] {
    std::this_thread::sleep_for(5ms);
    box.put(5, torque(3.0));
  });
  EXPECT_TRUE(box.wait_for(5, std::chrono::steady_clock::now() + 2s, out));
  answer.join();
  EXPECT_EQ(out.tau_nm, Vec3::Constant(3.0));
  EXPECT_EQ(box.stale(), 1u);
  EXPECT_EQ(box.unexpected(), 1u);
  box.expect(6);
  EXPECT_FALSE(box.wait_for(6, std::chrono::steady_clock::now() + 1ms, out)) << "the answer to 5 is not one to 6";
}

TEST(ClockMode, ParsesTheTwoModes) {
  EXPECT_EQ(parse_clock_mode("lockstep"), ClockMode::Lockstep);
  EXPECT_EQ(parse_clock_mode("realtime"), ClockMode::Realtime);
  EXPECT_THROW(parse_clock_mode("wallclock"), std::invalid_argument);
}
