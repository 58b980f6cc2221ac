#pragma once
// The periodic driver over a Backend: one control period at a time it publishes the state k,
// takes the command answering k and holds it over the period (CommandGate decides which).
// - Lockstep (backends that can step): the loop runs on the caller's thread and steps the plant as
//   soon as the answer to the current state is in the inbox; deterministic, as fast as the graph
//   answers. The DDS listener only fills the inbox: no lock is held while a state goes out, so a
//   controller answering inside that write (Fast DDS delivers intra-process in the writer's
//   thread: a composed deployment) puts its command into the inbox and returns.
// - Real time: the wall clock (a simulator) or the device (the robot is the clock) paces; a
//   command later than deadline_fraction of the period after the state went out is late.
// The run ends at the plan's end on the plant's clock (set_run_end) or after a duration.
// Transport-free: the DDS adapter (plant_node.hpp) supplies the inbox and the sink, tests a fake clock.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>

#include "trep/plant/backend.hpp"
#include "trep/plant/command_gate.hpp"

namespace trep::plant {

class Clock {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  virtual ~Clock() = default;
  virtual time_point now() const = 0;
  virtual void sleep_until(time_point t) = 0;
};

class SteadyClock : public Clock {
 public:
  time_point now() const override { return std::chrono::steady_clock::now(); }
  void sleep_until(time_point t) override;
};

// Where the driver waits for the answer to the state it published.
class CommandInbox {
 public:
  virtual ~CommandInbox() = default;
  // The period whose answer is awaited next; called before its state goes out.
  virtual void expect(std::uint64_t seq) = 0;
  // The command answering `seq` if it arrives by `deadline`; false on timeout or shutdown.
  virtual bool wait_for(std::uint64_t seq, Clock::time_point deadline, Command& out) = 0;
};

// The inbox fed from another thread (the DDS listener). Keeps only the answer to the awaited
// period; counts answers to periods already closed (stale) and to periods not published yet.
// Its deadlines are on std::chrono::steady_clock (SteadyClock).
class Mailbox : public CommandInbox {
 public:
  void put(std::uint64_t seq, const Command& command);
  void expect(std::uint64_t seq) override;
  bool wait_for(std::uint64_t seq, Clock::time_point deadline, Command& out) override;
  std::uint64_t stale() const;
  std::uint64_t unexpected() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::uint64_t expected_ = 0;
  bool have_ = false;
  Command command_;
  std::uint64_t stale_ = 0, unexpected_ = 0;
};

// What goes out every period (trep/plant/state).
struct StateReport {
  std::uint64_t seq = 0;
  Sample sample;
  std::uint64_t late_commands = 0;
  bool safe_stop = false;  // the command held over the period just ended was the safe one
};

class StateSink {
 public:
  virtual ~StateSink() = default;
  // False if the transport refused it: counted, the loop goes on.
  virtual bool publish(const StateReport& report) = 0;
};

enum class ClockMode { Lockstep, Realtime };
// Throws std::invalid_argument naming the known modes.
ClockMode parse_clock_mode(const std::string& name);

struct DriverOptions {
  ClockMode clock = ClockMode::Lockstep;
  double period_s = 1e-3;
  double deadline_fraction = 0.8;  // real time: of the period, from the state going out
  int watchdog_periods = 10;       // 0: off
  double command_timeout_s = 10;   // lockstep: no answer within this ends the run with an error
  // Lockstep: the state goes out again after this long without its answer (a sample lost on a
  // best-effort loop, or in a reliable writer's proxy that was dropped); 0: never.
  double resend_after_s = 0;
  double duration_s = 0;           // > 0: the run ends this long after the first sample (else: set_run_end)
  CommandMode initial_mode = CommandMode::Torque;  // of the safe command before the first answer
};

struct RunReport {
  std::uint64_t periods = 0;           // commands applied (periods stepped)
  bool completed = false;              // reached the run's end
  bool interrupted = false;            // shutdown was requested
  std::string fault;                   // non-empty: the backend failed or the run stalled
  StopReason stop = StopReason::None;  // a latched safe stop, and why
  std::uint64_t stop_seq = 0;          // the first period that held the safe command
  GateCounters gate;
  std::uint64_t stale_commands = 0, unexpected_commands = 0, publish_failures = 0;
  std::uint64_t foreign_commands = 0;  // from a writer other than the graph's controller: never applied
  std::uint64_t invalid_mode_commands = 0;  // a mode value the IDL does not define: never applied
  std::uint64_t schedule_slips = 0;    // real time: the schedule restarted after a stall of more than a period
  std::uint64_t resent_states = 0;     // lockstep: states published again, their answer not in after resend_after_s
  double wall_s = 0;

  std::string summary(double period_s) const;
};

class PeriodicDriver {
 public:
  PeriodicDriver(Backend& backend, const model::ModelParams& params, const DriverOptions& options, StateSink& sink);

  // The plant's time at which the run ends (the plan's end); any thread, any time.
  void set_run_end(double end_stamp_s);

  // Lockstep: runs the whole loop on this thread. State 0 goes out at once (the plan is anchored
  // at it); each next state waits until the run's end is known (set_run_end or the duration),
  // then goes out, and the answer to it (from `inbox`, filled on any thread, or inside the state's
  // own write) steps the plant; a state unanswered after resend_after_s goes out again, as often as
  // it takes. Returns once the run ended, failed, stalled (no answer or no plan within
  // command_timeout_s) or shutdown was requested.
  RunReport run_lockstep(CommandInbox& inbox);

  // Real time: runs the whole loop on this thread, pacing with `clock` unless the device paces.
  RunReport run_realtime(Clock& clock, CommandInbox& inbox);

  // Latches the safe stop (e-stop, a limit); any thread.
  void request_stop();

 private:
  bool read_sample();
  bool end_reached() const;
  void publish();
  // Decides, writes and advances one period with `fresh` (nullptr: none), then reads the next sample.
  bool step(const Command* fresh);
  void fail(const char* what);
  // Lockstep: until the run's end is known; false on shutdown (interrupted) or a stall (fault).
  bool wait_for_run_end(std::chrono::steady_clock::duration stall);
  // Lockstep: the answer to state k_ into `out`, publishing the state again every resend_after_s;
  // false after `stall` or on shutdown.
  bool await_answer(CommandInbox& inbox, std::chrono::steady_clock::duration stall, Command& out);

  Backend& backend_;
  const model::ModelParams& params_;
  const DriverOptions options_;
  StateSink& sink_;
  const Capabilities capabilities_;
  CommandGate gate_;
  std::atomic<double> run_end_s_;
  std::atomic<bool> stop_requested_{false};

  std::mutex end_mutex_;  // lockstep: set_run_end wakes the loop waiting for the plan
  std::condition_variable end_known_;

  std::uint64_t k_ = 0;
  Sample sample_;
  bool have_first_ = false;
  bool safe_stop_last_ = false;
  StateReport report_msg_;
  RunReport report_;
};

}  // namespace trep::plant
