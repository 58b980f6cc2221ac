#include "trep/plant/plant_node.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "trep/components/app.hpp"
#include "trep/components/command_line.hpp"
#include "trep/components/convert.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/exit_guard.hpp"
#include "trep/components/realtime.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/plant/command_gate.hpp"

namespace trep::plant {
namespace {

using StateWriter = dds::Writer<PlantState, PlantStatePubSubType>;

// --lose-every N: the samples the loop loses on purpose, each period's first copy only (the resend
// gets through). Period k loses its state when k % N == N / 2 and its answer when k % N == 0, k > 0.
class Losses {
 public:
  explicit Losses(std::uint64_t every) : every_(every) {}
  // Loop thread.
  bool lose_state(std::uint64_t seq) {
    if (every_ == 0 || seq % every_ != every_ / 2 || seq == last_state_) return false;
    last_state_ = seq;
    ++states_;
    return true;
  }
  // Listener thread.
  bool lose_answer(std::uint64_t seq) {
    if (every_ == 0 || seq == 0 || seq % every_ != 0 || seq == last_answer_.load()) return false;
    last_answer_ = seq;
    ++answers_;
    return true;
  }
  std::string summary() const {
    return every_ == 0 ? std::string() : fmt::format("; lost on purpose (--lose-every {}): {} states, {} answers", every_, states_.load(), answers_.load());
  }

 private:
  const std::uint64_t every_;
  std::uint64_t last_state_ = 0;
  std::atomic<std::uint64_t> last_answer_{0}, states_{0}, answers_{0};
};

// The driver's reports as trep/plant/state samples. Called on the loop's thread only.
class DdsStateSink : public StateSink {
 public:
  DdsStateSink(StateWriter& writer, Source source, Losses& losses) : writer_(writer), losses_(losses) {
    msg_.source(source == Source::Hardware ? PLANT_HARDWARE : PLANT_SIMULATED);
  }
  bool publish(const StateReport& r) override {
    if (losses_.lose_state(r.seq)) return true;
    msg_.seq(r.seq);
    msg_.stamp_s(r.sample.stamp_s);
    convert::fill_plant_state(r.sample.state, msg_);
    msg_.base_ddx_m_s2(r.sample.base_ddx_m_s2);
    msg_.ddq(convert::to_array(r.sample.ddq_rad_s2));
    msg_.tau_applied(convert::to_array(r.sample.tau_applied_nm));
    msg_.torque_limited(r.sample.torque_limited);
    msg_.late_commands(r.late_commands);
    msg_.safe_stop(r.safe_stop);
    return writer_.write(msg_);
  }

 private:
  StateWriter& writer_;
  Losses& losses_;
  PlantState msg_;
};

// `msg` has a mode of the IDL (checked by the listener).
Command to_command(const JointCommand& msg) {
  Command c;
  c.mode = msg.mode() == COMMAND_VELOCITY ? CommandMode::Velocity : CommandMode::Torque;
  c.tau_nm = convert::to_vec3(msg.tau());
  c.dq_ref_rad_s = convert::to_vec3(msg.dq_ref());
  return c;
}

// Deactivates the backend on every way out of the run, exceptions included.
class Activation {
 public:
  explicit Activation(Backend& backend) : backend_(backend) {}
  ~Activation() { end(); }
  void end() {
    if (ended_) return;
    ended_ = true;
    if (backend_.deactivate() != Status::Ok) spdlog::error("deactivating the plant failed: {}", backend_.last_error());
  }
  Activation(const Activation&) = delete;
  Activation& operator=(const Activation&) = delete;

 private:
  Backend& backend_;
  bool ended_ = false;
};

}  // namespace

void add_plant_node_flags(CLI::App& app, PlantNodeOptions& options, std::string& clock) {
  DriverOptions& driver = options.driver;
  app.add_option("--clock", clock, fmt::format("lockstep (deterministic; a plant that can step) or realtime (default {})", clock));
  app.add_option("--duration", driver.duration_s, "run length [s] on the plant's clock (default: until the plan's end)")
      ->check(positive_up_to(kMaxRunS, "s"));
  app.add_option("--expect-readers", options.expect_state_readers,
                 "state readers that must match before the first state (default 1)")
      ->check(integer_in(1, kMaxReaders));
  add_peers_option(app, options.peers_flag);
  app.add_option("--start-timeout", options.start_timeout_s, "seconds to wait for the graph to match (default 30)")
      ->check(positive_up_to(kMaxStartTimeoutS, "s"));
  app.add_option("--command-timeout", driver.command_timeout_s,
                 "lockstep: seconds to wait for each command before failing (default 10)")
      ->check(positive_up_to(kMaxStartTimeoutS, "s"));
  app.add_option("--deadline-fraction", driver.deadline_fraction,
                 "realtime: part of the period after the state went out a command may take before it counts as late "
                 "(default 0.8)")
      ->check(positive_up_to(1.0));
  app.add_option("--watchdog-periods", driver.watchdog_periods,
                 fmt::format("realtime: periods without a fresh command before the safe stop latches (default 10, 0 off); "
                             "before the first fresh command {} times as many",
                             CommandGate::kStartupAllowance))
      ->check(integer_in(0, 1000));
  app.add_option("--rt-priority", options.rt_priority,
                 fmt::format("realtime: SCHED_FIFO priority and locked memory for every thread (default {}; 0: normal "
                             "scheduling)", options.rt_priority))
      ->check(integer_in(0, 99));
  driver.resend_after_s = -1;  // the transport's default unless given
  app.add_option("--loop-transport", options.loop_transport_flag,
                 "lockstep: how the command reader takes the answers: reliable, or best_effort (lost samples are "
                 "resent by seq; default reliable)");
  app.add_option("--resend-after", driver.resend_after_s,
                 fmt::format("lockstep: seconds without an answer after which the state goes out again (default {} "
                             "best-effort, {} reliable; 0: never)",
                             kResendAfterBestEffortS, kResendAfterReliableS))
      ->check(finite_in(0, kMaxStartTimeoutS, "s"));
  app.add_option("--lose-every", options.lose_every,
                 "test: lose one state and one answer in every N periods on purpose (lockstep; default 0: off)")
      ->check(integer_in(0, 1000000));
}

void enter_realtime_scheduling(const PlantNodeOptions& options) {
  if (options.driver.clock == ClockMode::Realtime && options.rt_priority > 0)
    log_realtime(enter_realtime(options.rt_priority), options.rt_priority);
}

void finish_plant_node_flags(PlantNodeOptions& options, const std::string& clock, double period_s) {
  options.peers = dds::parse_peers(options.peers_flag, "--peers");
  options.driver.clock = parse_clock_mode(clock);
  options.driver.period_s = period_s;
  options.loop_transport = topics::parse_loop_transport(options.loop_transport_flag);
  const bool best_effort = options.loop_transport == topics::LoopTransport::BestEffort;
  const bool lockstep = options.driver.clock == ClockMode::Lockstep;
  if (best_effort && !lockstep)
    throw std::invalid_argument("--loop-transport best_effort: lockstep only (in real time a lost answer is a late period)");
  if (options.lose_every == 1) throw std::invalid_argument("--lose-every: expected 0 (off) or at least 2");
  if (options.lose_every > 0 && !lockstep) throw std::invalid_argument("--lose-every: lockstep only");
  if (options.driver.resend_after_s < 0)
    options.driver.resend_after_s = lockstep ? (best_effort ? kResendAfterBestEffortS : kResendAfterReliableS) : 0;
  if (options.lose_every > 0 && options.driver.resend_after_s == 0)
    throw std::invalid_argument("--lose-every with --resend-after 0: the first lost sample would stall the run");
}

namespace {
int run_reporting(lifecycle::Reporter& lifecycle, Backend& backend, const model::ModelParams& params,
                  const PlantNodeOptions& options, dds::Participant& participant);
}  // namespace

int run_plant_node(Backend& backend, const model::ModelParams& params, const PlantNodeOptions& options,
                   dds::Participant& participant) {
  lifecycle::Reporter lifecycle(participant, participant.name());
  return lifecycle.run([&] { return run_reporting(lifecycle, backend, params, options, participant); });
}

namespace {
int run_reporting(lifecycle::Reporter& lifecycle, Backend& backend, const model::ModelParams& params,
                  const PlantNodeOptions& options, dds::Participant& participant) {
  if (backend.configure() != Status::Ok) throw std::runtime_error("cannot configure the plant: " + backend.last_error());
  const bool lockstep = options.driver.clock == ClockMode::Lockstep;

  StateWriter state_writer(participant, topics::kPlantState.name, topics::kPlantState.writer_profile);
  Losses losses(options.lose_every);
  DdsStateSink sink(state_writer, options.source, losses);
  PeriodicDriver driver(backend, params, options.driver, sink);
  Mailbox mailbox;
  // Commands move the robot: only the graph's controller is obeyed (the first command writer of a
  // participant named trep_controller); anyone else's are counted and dropped.
  std::atomic<std::uint64_t> foreign_commands{0};
  std::atomic<std::uint64_t> invalid_mode_commands{0};
  std::mutex controller_mutex;
  std::optional<eprosima::fastdds::dds::InstanceHandle_t> controller_writer;
  auto from_controller = [&](const eprosima::fastdds::dds::InstanceHandle_t& writer) {
    std::lock_guard<std::mutex> lock(controller_mutex);
    if (!controller_writer && participant.participant_name_of(writer) == dds::kControllerParticipant)
      controller_writer = writer;
    return controller_writer && *controller_writer == writer;
  };
  dds::Reader<JointCommand, JointCommandPubSubType> command_reader(
      participant, topics::kCommand.name, topics::loop_reader_profile(options.loop_transport),
      [&](const JointCommand& msg, const auto& info) {
        if (!from_controller(info.publication_handle)) {
          if (foreign_commands++ == 0)
            spdlog::warn("a command from a writer other than the graph's controller was ignored (counted from here on)");
          return;
        }
        // A wire value outside the IDL's enum answers nothing: the period goes without (late, then the watchdog).
        if (msg.mode() != COMMAND_TORQUE && msg.mode() != COMMAND_VELOCITY) {
          if (invalid_mode_commands++ == 0)
            spdlog::warn("a command with an unknown mode ({}) was ignored (counted from here on)",
                         static_cast<std::uint32_t>(msg.mode()));
          return;
        }
        if (losses.lose_answer(msg.seq())) return;
        // Only the mailbox: the loop steps on its own thread (in lockstep too), so this listener
        // holds no lock of the driver and never writes, even when called inside the state's write.
        mailbox.put(msg.seq(), to_command(msg));
      });
  std::atomic<bool> have_plan{false};
  dds::Reader<TrajectoryPlan, TrajectoryPlanPubSubType> plan_reader(
      participant, topics::kTrajectory.name, topics::kTrajectory.reader_profile, [&](const TrajectoryPlan& msg, const auto&) {
        if (options.driver.duration_s > 0 || have_plan.exchange(true)) return;  // the first plan sets the end
        try {
          const double end_s = convert::plan_end_stamp_s(msg);
          spdlog::info("plan '{}': the run ends at plant time {:.6f} s", msg.name(), end_s);
          driver.set_run_end(end_s);
        } catch (const std::invalid_argument& e) {
          spdlog::error("{}: ignored", e.what());
          have_plan = false;
        }
      });

  const std::vector<std::string> state_readers = dds::peers_not_matched(topics::kPlantState, options.peers, {});
  const std::string waiting_for = fmt::format("waiting for the state readers of {} (at least {}) and the controller's command writer",
                                              state_readers.empty() ? std::string("no peer") : fmt::format("{}", fmt::join(state_readers, ", ")),
                                              options.expect_state_readers);
  spdlog::info("{}", waiting_for);
  lifecycle.report(LifecycleState::LIFECYCLE_STARTING, waiting_for);
  const auto timeout = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(options.start_timeout_s));
  // Named, not only counted: a tool's reader (trep-topic) must not stand in for the logger's.
  auto missing = [&] {
    std::vector<std::string> out = dds::peers_not_matched(topics::kPlantState, options.peers, state_writer.matched_participants());
    const std::vector<std::string> writers = command_reader.matched_participants();
    if (std::find(writers.begin(), writers.end(), dds::kControllerParticipant) == writers.end())
      out.push_back(std::string(dds::kControllerParticipant) + "'s command writer");
    return out;
  };
  const WaitOutcome matched = wait_until(
      [&] { return state_writer.matched() >= options.expect_state_readers && missing().empty(); }, timeout);
  if (matched == WaitOutcome::Shutdown) {
    spdlog::info("interrupted while waiting for the graph");
    return 0;
  }
  if (matched == WaitOutcome::TimedOut) {
    const std::vector<std::string> absent = missing();
    throw std::runtime_error(fmt::format("{} of {} expected readers of {} and {} writers of {} matched within {} s{}",
                                         state_writer.matched(), options.expect_state_readers, dds::kPlantStateTopic,
                                         command_reader.matched(), dds::kCommandTopic, options.start_timeout_s,
                                         (absent.empty() ? std::string() : fmt::format("; not matched: {}", fmt::join(absent, ", "))) +
                                             replaced_ports_note()));
  }
  // Deactivated on every way out from here, a failed activation included (a robot stopped
  // mid-homing gets its stop, not its last homing rate).
  Activation activation(backend);
  if (backend.activate() != Status::Ok) throw std::runtime_error("cannot activate the plant: " + backend.last_error());
  if (Shutdown::requested()) {
    spdlog::info("interrupted while activating the plant");
    return 0;
  }
  lifecycle.report(LifecycleState::LIFECYCLE_READY, "graph matched");
  spdlog::info("graph matched: running {} at {} s per period{}",
               lockstep ? fmt::format("lockstep ({} loop, resend after {} s)", topics::loop_transport_name(options.loop_transport),
                                      options.driver.resend_after_s)
                        : std::string("in real time"),
               options.driver.period_s,
               options.driver.duration_s > 0 ? fmt::format(" for {} s", options.driver.duration_s)
                                             : std::string(" until the plan's end"));

  lifecycle.report(LifecycleState::LIFECYCLE_RUNNING, lockstep ? "lockstep" : "real time");
  RunReport report;
  if (lockstep) {
    report = driver.run_lockstep(mailbox);
  } else {
    SteadyClock clock;
    report = driver.run_realtime(clock, mailbox);
  }
  report.stale_commands = mailbox.stale();
  report.unexpected_commands = mailbox.unexpected();
  report.foreign_commands = foreign_commands.load();
  report.invalid_mode_commands = invalid_mode_commands.load();
  // The plant stops first (a robot must not wait for acknowledgements), then the readers get every
  // state before this process (and its writer history) goes away; bounded, so a dead reader cannot
  // hold the exit.
  lifecycle.report(LifecycleState::LIFECYCLE_STOPPING);
  activation.end();
  if (!dds::wait_for_acknowledgments(dds::kAcknowledgmentBudget, state_writer))
    spdlog::warn("some readers did not acknowledge the last states within {} ms", dds::kAcknowledgmentBudget.count());
  spdlog::info("{}{}{}", report.summary(options.driver.period_s), losses.summary(), dds::undecodable_note());
  int code = 0;
  if (!report.fault.empty()) {
    spdlog::error("fault: {}", report.fault);
    lifecycle.report(LifecycleState::LIFECYCLE_FAILED, "fault: " + report.fault);
    code = kExitSafeStop;
  } else if (report.stop != StopReason::None) {
    const Capabilities caps = backend.capabilities();
    const std::string why = report.stop == StopReason::UnsupportedMode
                                ? fmt::format("{}: this plant takes {} commands only", to_string(report.stop),
                                              caps.torque ? "torque" : "joint rate")
                                : to_string(report.stop);
    spdlog::error("the run ended in a safe stop ({}) from period {}", why, report.stop_seq);
    lifecycle.report(LifecycleState::LIFECYCLE_FAILED, fmt::format("safe stop ({}) from period {}", why, report.stop_seq));
    code = kExitSafeStop;
  }
  lifecycle.report(LifecycleState::LIFECYCLE_FINISHED, fmt::format("{} periods", report.periods));
  if (options.on_finished) options.on_finished();
  spdlog::default_logger()->flush();
  exit_if_teardown_hangs(code);
  return code;
}
}  // namespace

}  // namespace trep::plant
