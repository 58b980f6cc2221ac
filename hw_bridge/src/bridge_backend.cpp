#include "trep/hw_bridge/bridge_backend.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <condition_variable>

#include "trep/components/shutdown.hpp"

namespace trep::hw_bridge {

void load_bridge_device(BridgeOptions& options, const model::TrepModel& model, const std::string& device_file) {
  options.device = load_device_config(device_file, model.params.limits);
  options.estimator = load_state_estimator_config(device_file);
  options.period_s = model.control_period_s;
  options.home_q_rad = model.initial_state.q;
}

using plant::Status;
using namespace std::chrono_literals;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Statistics go out at about 10 Hz; transitions at once.
constexpr std::uint64_t kStatsEveryPeriods = 100;
// The robot re-arms on the first enable-off answer after its stop: a few packets at most.
constexpr double kArmTimeout_s = 2.0;
// After the run: enable-off answers so that the robot stops on a command, not on its watchdog.
constexpr int kStopAnswers = 50;

std::chrono::nanoseconds seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

std::string describe_violations(std::uint8_t v, const Measurement& m) {
  std::string text;
  auto add = [&](const std::string& what) { text += (text.empty() ? "" : ", ") + what; };
  for (int j = 0; j < 3; ++j)
    if (v & violation::joint(j)) add(fmt::format("joint {} at {:.2f} deg is outside its limits", j + 1, m.q_rad[j] * kRadToDeg));
  if (v & violation::kBase) add(fmt::format("base deflection {:.3f} mm beyond the limit", m.base_x_m * 1e3));
  if (v & violation::kGaugeSaturated) add("the strain gauge is saturated");
  return text;
}

}  // namespace

const char* to_string(BridgeState state) {
  switch (state) {
    case BridgeState::Idle: return "idle";
    case BridgeState::Ready: return "ready";
    case BridgeState::Running: return "running";
    case BridgeState::Fault: return "fault";
    case BridgeState::Estop: return "estop";
  }
  return "?";
}

BridgeBackend::BridgeBackend(const BridgeOptions& options)
    : options_(options), device_(options_.device), estimator_(options.estimator, options.period_s), jitter_(std::chrono::microseconds(20000)),
      latency_(std::chrono::microseconds(20000)) {}

BridgeBackend::~BridgeBackend() = default;

plant::Capabilities BridgeBackend::capabilities() const {
  plant::Capabilities c;
  c.lockstep = paced_;  // a paced robot steps exactly once per answer
  c.paced_by_device = true;
  c.velocity = true;
  return c;
}

std::string BridgeBackend::last_error() const {
  std::lock_guard<std::mutex> lock(status_mutex_);
  return error_;
}

Status BridgeBackend::fail(BridgeState state, const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    error_ = reason;
  }
  transition(state, reason);
  return Status::Error;
}

void BridgeBackend::transition(BridgeState state, const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    if (status_.state == state && status_.reason == reason) return;
    status_.state = state;
    status_.reason = reason;
  }
  state_ = state;
  spdlog::log(state == BridgeState::Fault || state == BridgeState::Estop ? spdlog::level::err : spdlog::level::info,
              "bridge {}: {}", to_string(state), reason);
  publish_stats(true);
}

void BridgeBackend::publish_stats(bool force) {
  if (!force && periods_ % kStatsEveryPeriods != 0) return;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    BridgeStatusSnapshot& s = status_;
    ++s.version;
    s.stamp_s = measurement_.robot_time_s;
    s.device_paced = paced_;
    s.estop_latched = estop_latch_.latched();
    s.safe_stop = safe_stop_;
    s.periods = periods_;
    s.period_mean_us = intervals_ ? interval_sum_us_ / static_cast<double>(intervals_) : 0.0;
    s.jitter_p50_us = jitter_.percentile_us(0.5);
    s.jitter_p99_us = jitter_.percentile_us(0.99);
    s.jitter_max_us = jitter_.max_us();
    s.latency_p50_us = latency_.percentile_us(0.5);
    s.latency_p99_us = latency_.percentile_us(0.99);
    s.latency_max_us = latency_.max_us();
    s.watchdog_trips = watchdog_trips_;
    s.packets_accepted = sensors_.counters().accepted();
    s.packets_rejected = sensors_.counters().rejected();
    s.packets_lost = sensors_.guard().skipped();
    s.packets_skipped = overrun_packets_;
    s.robot_rejected_commands = packet_.rejected_commands;
    if (force) s.rejected_by_class = sensors_.counters().to_string();  // allocates: transitions only
  }
  status_changed_.notify_all();
}

BridgeStatusSnapshot BridgeBackend::status() const {
  std::lock_guard<std::mutex> lock(status_mutex_);
  return status_;
}

bool BridgeBackend::wait_status_change(std::uint64_t version, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(status_mutex_);
  return status_changed_.wait_for(lock, timeout, [&] { return status_.version != version; });
}

std::string BridgeBackend::summary() const {
  const BridgeStatusSnapshot s = status();
  return fmt::format(
      "bridge {} ({}): {} periods; period mean {:.1f} us; jitter p50/p99/max {:.0f}/{:.0f}/{:.0f} us; "
      "sensor-in to command-out p50/p99/max {:.0f}/{:.0f}/{:.0f} us; sensor packets {}; lost {}; skipped (behind) {}; "
      "robot watchdog trips {}; commands the robot rejected {}",
      to_string(s.state), s.reason, s.periods, s.period_mean_us, s.jitter_p50_us, s.jitter_p99_us, s.jitter_max_us,
      s.latency_p50_us, s.latency_p99_us, s.latency_max_us, sensors_.counters().to_string(), s.packets_lost,
      s.packets_skipped, s.watchdog_trips, s.robot_rejected_commands);
}

BridgeBackend::Receive BridgeBackend::receive(std::chrono::nanoseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  do {
    if (Shutdown::requested()) return Receive::Shutdown;
    // Slices, so that a Ctrl-C is seen promptly while the robot is silent.
    const auto slice = std::clamp<std::chrono::nanoseconds>(deadline - Clock::now(), 0ns, 50ms);
    Datagram datagram;
    const ReceiveStatus st = link_->receive(buffer_.data(), buffer_.size(), datagram, slice);
    if (st == ReceiveStatus::error) {
      std::lock_guard<std::mutex> lock(status_mutex_);
      error_ = "receiving from the robot: " + link_->last_error();
      return Receive::Error;
    }
    if (st != ReceiveStatus::packet) continue;
    if (datagram.from != device_.robot) {
      sensors_.reject(PacketStatus::wrong_source);
      continue;
    }
    SensorPacket p;
    if (sensors_.receive(buffer_.data(), datagram.length, p) != PacketStatus::ok) continue;
    previous_measurement_ = measurement_;
    packet_ = p;
    measurement_ = measure(p, device_);
    estimator_.update(measurement_);
    const Clock::time_point now = Clock::now();
    if (have_packet_ && !stats_frozen_) {
      const auto interval = now - arrival_;
      const auto expected = seconds(options_.period_s * static_cast<double>(p.seq - previous_measurement_.seq));
      jitter_.add(interval > expected ? interval - expected : expected - interval);
      interval_sum_us_ += std::chrono::duration<double, std::micro>(interval).count();
      ++intervals_;
    }
    arrival_ = now;
    have_packet_ = true;
    return Receive::Packet;
  } while (Clock::now() < deadline);
  return Receive::Timeout;
}

std::uint64_t BridgeBackend::drain() {
  std::uint64_t drained = 0;
  while (receive(0ns) == Receive::Packet) ++drained;
  return drained;
}

BridgeBackend::Receive BridgeBackend::receive_newest(std::chrono::nanoseconds timeout) {
  return drain() > 0 ? Receive::Packet : receive(timeout);
}

bool BridgeBackend::answer(const model::Vec3& dq_rad_s, std::uint8_t enable_bits) {
  const CommandPacket c = to_command(++command_seq_, measurement_, dq_rad_s, enable_bits, device_);
  answered_seq_ = packet_.seq;
  CommandBytes bytes;
  encode(c, bytes);
  const bool sent = link_->send(device_.robot, bytes.data(), bytes.size());
  if (!stats_frozen_) latency_.add(Clock::now() - arrival_);
  return sent;
}

template <class Rate, class Done>
Status BridgeBackend::serve(const char* what, double timeout_s, Rate rate, Done done) {
  const auto deadline = Clock::now() + seconds(timeout_s);
  std::uint8_t enable = 0;
  model::Vec3 dq = model::Vec3::Zero();
  while (!done()) {
    if (Clock::now() > deadline) return fail(BridgeState::Fault, fmt::format("{}: not done within {:.1f} s", what, timeout_s));
    estop_latch_.update(packet_);
    if (estop_latch_.latched() || estop_requested_.load())
      return fail(BridgeState::Estop, fmt::format("{}: the e-stop is pressed", what));
    rate(dq, enable);
    if (!answer(dq, enable)) return fail(BridgeState::Fault, fmt::format("{}: cannot send: {}", what, link_->last_error()));
    switch (receive(seconds(silence_timeout_s()))) {
      case Receive::Packet: break;
      case Receive::Shutdown: return Status::Ok;
      case Receive::Timeout:
        return fail(BridgeState::Fault, fmt::format("{}: the robot went silent (no valid sensor packet for {} s)", what,
                                                    silence_timeout_s()));
      case Receive::Error: return fail(BridgeState::Fault, what + std::string(": ") + last_error());
    }
  }
  return Status::Ok;
}

Status BridgeBackend::configure() {
  try {
    link_ = std::make_unique<UdpLink>(device_.bridge, device_.allow_remote);
  } catch (const std::exception& e) {
    return fail(BridgeState::Fault, e.what());
  }
  transition(BridgeState::Idle, fmt::format("waiting for the robot at {} (sensor packets to {})", device_.robot.to_string(),
                                            link_->local().to_string()));
  switch (receive(seconds(options_.connect_timeout_s))) {
    case Receive::Packet: break;
    case Receive::Shutdown: return Status::Ok;
    case Receive::Timeout:
      return fail(BridgeState::Fault,
                  fmt::format("no sensor packet from the robot at {} within {} s (is the robot, or trep_robot_emulator "
                              "--bridge {}, running?)",
                              device_.robot.to_string(), options_.connect_timeout_s, link_->local().to_string()));
    case Receive::Error: return fail(BridgeState::Fault, last_error());
  }
  paced_ = packet_.paced();
  spdlog::info("published rates are estimates {} periods late, accelerations {} (base: {})",
               estimator_.rate_delay_periods(), estimator_.acceleration_delay_periods(),
               estimator_.base_acceleration_delay_periods() == 0 ? "the accelerometer, 0" : "the gauge, the same");
  if (paced_) spdlog::info("a paced robot has no clock: silence is a fault after {} s", options_.paced_receive_timeout_s);
  spdlog::info("robot found at {}: {} mode, robot clock at {:.3f} s", device_.robot.to_string(),
               paced_ ? "paced" : "real-time", measurement_.robot_time_s);
  // A paced robot waits for this answer before its next packet; enable off keeps it stopped.
  answer(model::Vec3::Zero(), 0);
  return Status::Ok;
}

Status BridgeBackend::activate() {
  if (Shutdown::requested()) return Status::Ok;
  if (!have_packet_) return fail(BridgeState::Fault, "not configured");
  // Packets queued while the graph matched are stale: answer only the newest.
  if (receive_newest(seconds(silence_timeout_s())) != Receive::Packet)
    return fail(BridgeState::Fault, "the robot went silent before the run");
  const auto armed = [&] { return (packet_.amplifier_status & amp_status::kArmed) != 0; };
  Status st = serve("re-arming the robot", kArmTimeout_s, [](model::Vec3& dq, std::uint8_t& en) { dq.setZero(), en = 0; },
                    armed);
  if (st != Status::Ok || Shutdown::requested()) return st;

  // The arm held by its brakes (every joint disabled) and at rest: the gauge's mean is its offset.
  GaugeTare tare(device_.tare_samples);
  st = serve("taring the strain gauge", device_.tare_samples * options_.period_s * 4 + 1.0,
             [](model::Vec3& dq, std::uint8_t& en) { dq.setZero(), en = 0; },
             [&] {
               tare.add(packet_.gauge_counts, device_);
               return tare.done() || tare.saturated();
             });
  if (st != Status::Ok || Shutdown::requested()) return st;
  if (tare.saturated()) return fail(BridgeState::Fault, "taring the strain gauge: a reading was saturated");
  device_.gauge_offset_counts = tare.offset_counts();
  measurement_ = measure(packet_, device_);  // the settling below refills the estimator's windows after the offset step
  spdlog::info("strain gauge tared: offset {:.1f} counts ({:.1f} counts noise) over {} readings", tare.offset_counts(),
               tare.noise_counts(), device_.tare_samples);

  // Homing: a straight line in joint space to the plan's start posture, slowly, within limits.
  if (!within_joint_limits(measurement_.q_rad, device_) || !within_joint_limits(options_.home_q_rad, device_))
    return fail(BridgeState::Fault, "homing: the arm or its start posture is outside the joint limits");
  const double distance_rad = (options_.home_q_rad - measurement_.q_rad).cwiseAbs().maxCoeff();
  const double homing_timeout_s = 3 * distance_rad / device_.homing_max_rate_rad_s + 5.0;
  model::Vec3 previous = model::Vec3::Zero();
  std::uint8_t violated = 0;
  st = serve(
      "homing", homing_timeout_s,
      [&](model::Vec3& dq, std::uint8_t& en) {
        dq = homing_rates(measurement_.q_rad, options_.home_q_rad, previous, options_.period_s, device_);
        previous = dq;
        en = kEnableAll;
      },
      [&] {
        violated = limit_violations(measurement_, device_);
        return violated != 0 || (homed(measurement_.q_rad, options_.home_q_rad, device_) && previous.isZero());
      });
  if (st != Status::Ok || Shutdown::requested()) return st;
  if (violated != 0) return fail(BridgeState::Fault, "homing: " + describe_violations(violated, measurement_));
  // Held at rest for a moment: the run starts from a settled posture. Counted in the robot's
  // periods, so that a paced robot's run is the same whatever the wall clock did.
  const auto settle_periods = static_cast<std::uint64_t>(std::llround(options_.settle_s / options_.period_s));
  const std::uint64_t settle_until_seq = packet_.seq + settle_periods;
  st = serve("settling", options_.settle_s * 4 + 2.0, [](model::Vec3& dq, std::uint8_t& en) { dq.setZero(), en = kEnableAll; },
             [&] { return packet_.seq >= settle_until_seq; });
  if (st != Status::Ok || Shutdown::requested()) return st;

  jitter_ = DurationHistogram(std::chrono::microseconds(20000));
  latency_ = DurationHistogram(std::chrono::microseconds(20000));
  interval_sum_us_ = 0;
  intervals_ = 0;
  transition(BridgeState::Ready,
             fmt::format("homed at [{:.2f} {:.2f} {:.2f}] deg, gauge offset {:.1f} counts", measurement_.q_rad[0] * kRadToDeg,
                         measurement_.q_rad[1] * kRadToDeg, measurement_.q_rad[2] * kRadToDeg, tare.offset_counts()));
  return Status::Ok;
}

Status BridgeBackend::read(plant::Sample& out) {
  if (periods_ == 0 && state_ == BridgeState::Ready)
    transition(BridgeState::Running, "the controller's commands reach the robot");
  estop_latch_.update(packet_);
  if (estop_requested_.load()) estop_latch_.press();
  if (reset_requested_.exchange(false)) handle_reset();
  if (estop_latch_.latched() && !estop_reported_) {
    estop_reported_ = true;
    transition(BridgeState::Estop, packet_.estop_pressed ? "the robot's e-stop input" : "e-stop requested");
  }
  const std::uint8_t v = limit_violations(measurement_, device_);
  if (v != 0 && !limit_latched_) {
    limit_latched_ = true;
    transition(BridgeState::Fault, "limit: " + describe_violations(v, measurement_));
  }
  const bool robot_watchdog = (packet_.amplifier_status & amp_status::kWatchdogTripped) != 0;
  if (robot_watchdog && !watchdog_seen_) {
    ++watchdog_trips_;
    transition(BridgeState::Fault, "the robot's own watchdog stopped it (answers too late or lost)");
  }
  watchdog_seen_ = robot_watchdog;

  const EstimatedState& e = estimator_.estimate();
  out.stamp_s = measurement_.robot_time_s;
  out.state = e.state;
  out.ddq_rad_s2 = e.ddq_rad_s2;
  out.base_ddx_m_s2 = e.base_ddx_m_s2;
  out.tau_applied_nm.setZero();  // velocity-servoed drives do not report torque
  out.torque_limited = (packet_.amplifier_status & amp_status::kTorqueLimited) != 0;
  out.stop_requested = limit_latched_ || estop_latch_.latched() || watchdog_seen_;
  // Robot periods since the packet answered last: more than 1 when this process fell behind.
  out.periods = packet_.seq > answered_seq_ ? static_cast<std::uint32_t>(std::min<std::uint64_t>(packet_.seq - answered_seq_, 1000)) : 1;
  publish_stats(false);
  return Status::Ok;
}

Status BridgeBackend::write(const plant::Command& command) {
  if (command.stop != plant::StopReason::None && !safe_stop_) {
    safe_stop_ = true;
    if (command.stop == plant::StopReason::Watchdog) {
      transition(BridgeState::Fault, "safe stop: the driver's watchdog (no fresh command from the controller)");
    } else if (command.stop == plant::StopReason::StartupWatchdog) {
      transition(BridgeState::Fault, "safe stop: the driver's watchdog (no fresh command from the controller since the start)");
    } else if (command.stop == plant::StopReason::UnsupportedMode) {
      transition(BridgeState::Fault, "safe stop: refused a torque command (the robot takes joint rates only)");
    }
  }
  // Every stop (the driver's safe command, an e-stop, a limit) is zero rate with the amplifiers
  // off: the brakes hold the arm, and no stale or unexpected command can move it.
  const bool stop = command.stop != plant::StopReason::None || estop_latch_.latched() || limit_latched_ ||
                    command.mode != model::CommandMode::Velocity;
  const bool sent = stop ? answer(model::Vec3::Zero(), 0) : answer(command.dq_ref_rad_s, kEnableAll);
  ++periods_;
  if (!sent) {
    std::lock_guard<std::mutex> lock(status_mutex_);
    error_ = "cannot send to the robot: " + link_->last_error();
    return Status::Error;
  }
  return Status::Ok;
}

Status BridgeBackend::advance() {
  switch (receive(seconds(silence_timeout_s()))) {
    case Receive::Packet: break;
    case Receive::Shutdown: return Status::Ok;  // the driver stops at its next check
    case Receive::Timeout:
      fail(BridgeState::Fault,
           fmt::format("the robot went silent: no valid sensor packet for {} s", silence_timeout_s()));
      return Status::Timeout;
    case Receive::Error: return fail(BridgeState::Fault, last_error());
  }
  // Behind the robot (this process was descheduled): answer only the newest packet, as an answer
  // to an older one would come too late to be applied. The skipped ones still feed the estimator.
  if (!paced_) overrun_packets_ += drain();
  return Status::Ok;
}

Status BridgeBackend::deactivate() {
  publish_stats(true);  // the loop's statistics, before the stop's answers
  stats_frozen_ = true;
  if (link_ && have_packet_) {
    for (int i = 0; i < kStopAnswers; ++i) {
      answer(model::Vec3::Zero(), 0);
      if (receive(seconds(std::min(device_.receive_timeout_s, 0.05))) != Receive::Packet) break;
    }
  }
  const BridgeState state = status().state;
  if (state != BridgeState::Fault && state != BridgeState::Estop)
    transition(BridgeState::Idle, "run over: the robot is stopped and disabled");
  publish_stats(true);
  return Status::Ok;
}

void BridgeBackend::estop(const std::string& source) {
  estop_requested_ = true;
  spdlog::warn("e-stop from {}", source.empty() ? "an unnamed sender" : source);
}

void BridgeBackend::reset_estop(const std::string& source) {
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    reset_source_ = source.empty() ? "an unnamed sender" : source;
  }
  reset_requested_ = true;
}

void BridgeBackend::handle_reset() {
  std::string source;
  {
    std::lock_guard<std::mutex> lock(status_mutex_);
    source = reset_source_;
  }
  // The latch clears only once the robot itself has released its input and re-armed.
  if (!estop_latch_.latched()) return;
  if (!estop_latch_.reset()) {
    spdlog::warn("e-stop reset by {} refused: the robot's e-stop is still pressed or latched", source);
    return;
  }
  estop_requested_ = false;
  estop_reported_ = false;
  transition(BridgeState::Ready, fmt::format("e-stop reset by {}: the run stays stopped (start a new run to move)", source));
}

}  // namespace trep::hw_bridge
