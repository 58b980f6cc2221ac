#pragma once
// Decides, once per control period, which command the plant holds over it: the fresh answer to
// the current state if it is usable, else the previous one (late), and the safe command once
// watchdog_periods periods in a row went without a usable answer (armed by the first usable
// command: until then the safe command is held anyway, and kStartupAllowance times as many late
// periods in a row are a fault too: a controller that never answers in time), or a command the plant cannot
// take arrived, or the caller stopped it (e-stop, limits). The safe stop latches until reset().
// Pure logic: no clock, no transport, no allocation; real-time safe.
#include <cstdint>

#include "trep/plant/backend.hpp"

namespace trep::plant {


struct GateCounters {
  std::uint64_t late = 0;               // periods without a usable fresh command (previous one held)
  std::uint64_t rejected_nonfinite = 0; // fresh commands with a NaN or inf value
  std::uint64_t rejected_mode = 0;      // fresh commands in a mode the plant cannot take
  std::uint64_t max_late_burst = 0;     // longest run of consecutive late periods once armed (what the watchdog sees)
  std::uint64_t late_before_first = 0;  // of `late`: periods before the first usable command (start-up)
};

class CommandGate {
 public:
  // Before the first usable answer the watchdog allows this many times its periods: a controller's
  // first answers come late while it warms up (12 periods seen in a healthy real-time start).
  static constexpr std::uint64_t kStartupAllowance = 50;
  // watchdog_periods = 0 disables the watchdog. The plant holds safe_command(initial_mode) until
  // the first usable command.
  CommandGate(const model::ModelParams& params, const Capabilities& capabilities, int watchdog_periods,
              CommandMode initial_mode);

  // The command to hold over this period; `fresh` answers it (nullptr: none arrived in time).
  // `state` is the plant's state at the period start (the torque-mode safe stop damps it).
  // `periods`: the plant's periods since the previous decision (more than 1 when a robot's packets
  // were skipped: those periods held the previous command too, and count for the watchdog).
  const Command& decide(const Command* fresh, const model::RobotState& state, std::uint32_t periods = 1);

  // Latches the safe stop from outside (e-stop, a limit); the next decide() applies it.
  void request_stop() { latch(StopReason::Requested); }
  // Clears a latched stop (an explicit reset); the previous command is not resumed: the next
  // usable fresh command is.
  void reset();

  bool stopped() const { return stop_ != StopReason::None; }
  StopReason stop_reason() const { return stop_; }
  std::uint64_t consecutive_late() const { return consecutive_late_; }
  const GateCounters& counters() const { return counters_; }

 private:
  void latch(StopReason reason);

  const model::ModelParams& params_;
  const Capabilities capabilities_;
  const std::uint64_t watchdog_periods_;
  Command held_;
  Command applied_;
  bool have_fresh_ = false;  // a usable command arrived since the start or the last reset
  StopReason stop_ = StopReason::None;
  std::uint64_t consecutive_late_ = 0;
  GateCounters counters_;
};

}  // namespace trep::plant
