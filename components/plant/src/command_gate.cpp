#include "trep/plant/command_gate.hpp"

namespace trep::plant {

const char* to_string(Status status) {
  switch (status) {
    case Status::Ok: return "ok";
    case Status::Timeout: return "timeout";
    case Status::Error: return "error";
  }
  return "?";
}

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::None: return "none";
    case StopReason::Watchdog: return "watchdog";
    case StopReason::StartupWatchdog: return "watchdog: no usable answer since the start";
    case StopReason::UnsupportedMode: return "a command in a mode this plant cannot take";
    case StopReason::Requested: return "stop requested";
  }
  return "?";
}

Command safe_command(CommandMode mode, const model::ModelParams& params, const model::RobotState& state) {
  Command c;
  c.mode = mode;
  if (mode == CommandMode::Torque) c.tau_nm = model::safe_stop_torque(params, state.dq);
  return c;
}

CommandGate::CommandGate(const model::ModelParams& params, const Capabilities& capabilities, int watchdog_periods,
                         CommandMode initial_mode)
    : params_(params),
      capabilities_(capabilities),
      watchdog_periods_(watchdog_periods > 0 ? static_cast<std::uint64_t>(watchdog_periods) : 0) {
  held_.mode = initial_mode;
}

void CommandGate::latch(StopReason reason) {
  if (stop_ == StopReason::None) stop_ = reason;
}

void CommandGate::reset() {
  stop_ = StopReason::None;
  consecutive_late_ = 0;
  have_fresh_ = false;
  held_ = safe_command(held_.mode, params_, model::RobotState{});
}

const Command& CommandGate::decide(const Command* fresh, const model::RobotState& state, std::uint32_t periods) {
  bool usable = false;
  if (fresh != nullptr) {
    const bool velocity = fresh->mode == CommandMode::Velocity;
    if (!(velocity ? capabilities_.velocity : capabilities_.torque)) {
      ++counters_.rejected_mode;
      held_.mode = capabilities_.velocity ? CommandMode::Velocity : CommandMode::Torque;
      latch(StopReason::UnsupportedMode);
    } else if (!(velocity ? fresh->dq_ref_rad_s : fresh->tau_nm).allFinite()) {
      ++counters_.rejected_nonfinite;
    } else {
      usable = true;
    }
  }
  // Skipped periods (periods > 1) held the previous command: late, whatever this one brings.
  const std::uint64_t late = (periods > 1 ? periods - 1 : 0) + (usable ? 0 : 1);
  counters_.late += late;
  if (!have_fresh_) counters_.late_before_first += late;
  consecutive_late_ += late;
  // Armed by the first usable command: until then the safe command is held anyway, and only a
  // controller that never answers in time within the start-up allowance is a fault.
  if (have_fresh_) {
    if (consecutive_late_ > counters_.max_late_burst) counters_.max_late_burst = consecutive_late_;
    if (watchdog_periods_ > 0 && consecutive_late_ >= watchdog_periods_) latch(StopReason::Watchdog);
  } else if (watchdog_periods_ > 0 && !usable && consecutive_late_ >= kStartupAllowance * watchdog_periods_) {
    latch(StopReason::StartupWatchdog);
  }
  if (usable) {
    held_ = *fresh;
    have_fresh_ = true;
    consecutive_late_ = 0;
  }
  // Before any usable command there is nothing to hold but the safe command.
  applied_ = (stopped() || !have_fresh_) ? safe_command(held_.mode, params_, state) : held_;
  applied_.stop = stop_;
  return applied_;
}

}  // namespace trep::plant
