// RobotEmulator: the period loop (real time or paced) over the Simbody plant and a UdpLink.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "trep/components/shutdown.hpp"
#include "trep/hw_bridge/conversions.hpp"
#include "trep/hw_bridge/emulator.hpp"
#include "trep/plant_sim/simbody_plant.hpp"

namespace trep::hw_bridge {
namespace {

// Paced: an unanswered sensor packet goes out again this often (the bridge may not listen yet).
constexpr std::int64_t kPacedResendNs = 50'000'000;
constexpr int kDelayedSubsteps = 2;

using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

plant_sim::PlantOptions plant_options(const model::TrepModel& model) {
  plant_sim::PlantOptions o;
  o.velocity_servo = model.velocity_servo;  // the real TREP-R is velocity-servoed
  return o;
}

// Slices of a wait, so Ctrl-C is seen promptly even when the peer is silent.
constexpr std::int64_t kMaxWaitNs = 50'000'000;

}  // namespace

struct RobotEmulator::Impl {
  Impl(const model::TrepModel& m, const DeviceConfig& d, const EmulatorConfig& c, const EmulatorOptions& o)
      : model(m),
        device(d),
        config(c),
        options(o),
        link(o.local, d.allow_remote),
        plant(m.params, plant_options(m)),
        supervisor(device),
        answers(o.paced ? 1 : d.max_answer_age_periods),
        log(o.log_path, c.log_flush_lines),
        period_ns(std::llround(m.control_period_s * 1e9)),
        clock_start_ns(static_cast<std::uint64_t>(std::llround(c.robot_clock_start_s * 1e9))),
        delay_ns(std::llround(c.delay_s * 1e9)),
        noise_rng(c.seed),
        loss_rng(c.seed ^ 0x9E3779B97F4A7C15ull),
        loss(c.loss_probability) {
    model::RobotState initial = m.initial_state;
    if (o.initial_q_rad) initial.q = *o.initial_q_rad;
    plant.reset(initial);
    // One integration per period; with a transport delay, halves, so delayed packets leave nearly on time.
    substeps = delay_ns > 0 ? kDelayedSubsteps : 1;
    if (o.duration_s > 0) max_periods = static_cast<std::uint64_t>(std::llround(o.duration_s / m.control_period_s));
  }

  // Sends what the delay line has released, reads every datagram waiting, validates what is due.
  void service_io() noexcept {
    const std::int64_t now = now_ns();
    while (const DelayLine::Entry* e = outbound.due(now)) {
      send_now(e->bytes.data(), e->length);
      outbound.pop();
    }
    Datagram dg;
    while (link.receive(rx.data(), rx.size(), dg, std::chrono::nanoseconds::zero()) == ReceiveStatus::packet) {
      ++stats.command_received;
      if (loss_probability_positive() && loss(loss_rng)) {
        ++stats.command_lost;
      } else if (delay_ns == 0) {
        process(rx.data(), dg.length, dg.from);
      } else if (!inbound.push(now + delay_ns, rx.data(), dg.length, dg.from)) {
        ++stats.delay_overflow;
      }
    }
    while (const DelayLine::Entry* e = inbound.due(now)) {
      process(e->bytes.data(), e->length, e->from);
      inbound.pop();
    }
  }

  // Waits for a datagram or until `until_ns` (or the next release of a delayed one).
  void wait_io(std::int64_t until_ns) noexcept {
    for (const DelayLine* line : {&outbound, &inbound})
      if (auto r = line->next_release_ns()) until_ns = std::min(until_ns, *r);
    const std::int64_t wait = std::min(until_ns - now_ns(), kMaxWaitNs);
    if (wait > 0) link.wait_readable(std::chrono::nanoseconds(wait));
  }

  bool loss_probability_positive() const { return config.loss_probability > 0; }

  void send_now(const std::uint8_t* data, std::size_t len) noexcept {
    if (link.send(options.bridge, data, len)) {
      ++stats.sensor_sent;
    } else {
      ++stats.send_errors;
    }
  }

  void process(const std::uint8_t* data, std::size_t len, const Endpoint& from) noexcept {
    if (from != options.bridge) {
      commands.reject(PacketStatus::wrong_source);
      return;
    }
    CommandPacket c;
    const PacketStatus s =
        commands.receive(data, len, c, [this](const CommandPacket& p) { return answers.check(p); });
    if (s != PacketStatus::ok) return;
    supervisor.command(c);
    answered_seq = std::max(answered_seq, c.answers_seq);
  }

  bool estop_now(std::uint64_t period) noexcept {
    if (options.estop_at_s && !estop_at_done && period * model.control_period_s >= *options.estop_at_s - 1e-12) {
      EstopInput::press();
      estop_at_done = true;
    }
    const std::uint64_t presses = EstopInput::presses();
    const bool pressed = EstopInput::pressed() || presses != estop_presses_seen;
    stats.estop_presses += presses - estop_presses_seen;
    estop_presses_seen = presses;
    return pressed;
  }

  // Samples the sensors at the period start and sends (or delays, or loses) the packet.
  void send_sensor(std::uint64_t seq, std::uint64_t robot_time_ns, bool estop) noexcept {
    const model::RobotState s = plant.state();
    SensorPacket p;
    p.flags = static_cast<std::uint16_t>((options.paced ? sensor_flag::kPaced : 0) |
                                         (device.accelerometer ? sensor_flag::kAccelerometer : 0));
    p.seq = seq;
    p.robot_time_ns = robot_time_ns;
    for (int j = 0; j < 3; ++j) p.encoder_counts[j] = encoder_counts(s.q[j], j, device);
    p.gauge_counts = gauge_counts(s.base_x_m, config.gauge_offset_counts, config.gauge_noise_counts * normal(noise_rng),
                                  device);
    if (device.accelerometer)
      p.accel_counts = accel_counts(plant.base_acceleration_m_s2() + config.accel_noise_m_s2 * normal(noise_rng), device);
    p.amplifier_status = static_cast<std::uint16_t>(supervisor.status() | (torque_limited ? amp_status::kTorqueLimited : 0));
    p.estop_pressed = estop;
    p.last_command_seq = supervisor.last_command_seq();
    p.rejected_commands = static_cast<std::uint32_t>(commands.counters().rejected());
    encode(p, tx);
    answers.sent(seq, robot_time_ns);
    transmit();
  }

  // The encoded sensor packet in `tx` onto the link: lost, delayed or sent now.
  void transmit() noexcept {
    if (loss_probability_positive() && loss(loss_rng)) {
      ++stats.sensor_lost;
    } else if (delay_ns == 0) {
      send_now(tx.data(), tx.size());
    } else if (!outbound.push(now_ns() + delay_ns, tx.data(), tx.size(), options.local)) {
      ++stats.delay_overflow;
    }
  }

  // One period of the plant in servo-sample steps, servicing the link between them (so delayed
  // packets leave on time even while the physics runs).
  void step_period(const DriveSupervisor::Output& out, AppliedLog::Line& line) {
    const double h = model.control_period_s / substeps;
    model::Vec3 tau_sum = model::Vec3::Zero();
    bool limited = false;
    std::chrono::nanoseconds physics{0};
    for (int i = 0; i < substeps; ++i) {
      const auto t0 = Clock::now();
      tau_sum += plant.step_velocity(out.dq_ref_rad_s, h);
      physics += Clock::now() - t0;
      limited = limited || plant.last_torque_limited();
      service_io();
    }
    step_time.add(physics);
    torque_limited = limited;
    line.tau_nm = tau_sum / substeps;
  }

  void run() {
    const std::int64_t wall_start = now_ns();
    std::int64_t tick = wall_start;
    for (std::uint64_t k = 0; (max_periods == 0 || k < max_periods) && !Shutdown::requested(); ++k) {
      const std::uint64_t seq = k + 1;
      const std::uint64_t robot_time_ns = clock_start_ns + k * static_cast<std::uint64_t>(period_ns);
      const std::int64_t start = now_ns();
      if (!options.paced) {
        if (start - tick > period_ns) ++stats.late_ticks;
        lateness.add(std::chrono::nanoseconds(start - tick));
      }
      service_io();
      const bool estop = estop_now(k);
      supervisor.begin_period(estop, seq);

      AppliedLog::Line line;
      line.seq = seq;
      line.robot_time_ns = robot_time_ns;
      line.estop = estop;
      const model::RobotState state = plant.state();
      line.q = state.q;
      line.dq = state.dq;
      line.base_x_m = state.base_x_m;
      send_sensor(seq, robot_time_ns, estop);

      if (options.paced) wait_for_answer(seq);
      if (Shutdown::requested()) break;
      const DriveSupervisor::Output out = supervisor.output(state.q);
      line.command_seq = out.command_seq;
      line.answers_seq = out.answers_seq;
      line.enable_bits = out.enabled;
      line.dq_ref = out.dq_ref_rad_s;
      line.watchdog_tripped = supervisor.watchdog_tripped();
      line.armed = supervisor.armed();
      line.status = supervisor.status();
      step_period(out, line);
      log.add(line);
      ++stats.periods;

      if (!options.paced) {
        tick += period_ns;
        // Behind by more than a period: start again from now rather than rush a burst of periods.
        if (now_ns() - tick > period_ns) tick = now_ns();
        while (now_ns() < tick && !Shutdown::requested()) {
          wait_io(tick);
          service_io();
        }
      }
    }
    // Delayed sensor packets still in the line go out, so the peer sees the whole run.
    while (outbound.size() > 0 && !Shutdown::requested()) {
      wait_io(*outbound.next_release_ns());
      service_io();
    }
    log.flush();
    if (log.failed()) spdlog::error("the applied log {} is incomplete: a write failed", options.log_path);
    if (stats.late_ticks > 0)
      spdlog::warn("fell behind real time {} times (physics p99 {:.0f} us per {:.0f} us period)", stats.late_ticks,
                   step_time.percentile_us(0.99), period_ns * 1e-3);
    stats.watchdog_trips = supervisor.watchdog_trips();
    stats.commands = commands.counters();
    wall_s = (now_ns() - wall_start) * 1e-9;
  }

  void wait_for_answer(std::uint64_t seq) {
    const std::int64_t deadline = now_ns() + std::llround(config.paced_timeout_s * 1e9);
    std::int64_t resend_at = now_ns() + kPacedResendNs;
    for (;;) {
      service_io();
      if (answered_seq >= seq || Shutdown::requested()) return;
      if (now_ns() >= deadline) {
        ++stats.paced_timeouts;
        return;
      }
      // The same packet again (a bridge that was not listening yet gets it; a duplicate is a replay it drops).
      if (now_ns() >= resend_at) {
        transmit();
        ++stats.paced_resends;
        resend_at = now_ns() + kPacedResendNs;
      }
      wait_io(std::min(deadline, resend_at));
    }
  }

  std::string summary() const {
    EmulatorStats s = stats;
    s.watchdog_trips = supervisor.watchdog_trips();
    s.commands = commands.counters();
    return fmt::format(
        "mode={} periods={} wall_s={:.3f} sensor_sent={} sensor_lost={} send_errors={} command_received={} "
        "command_lost={} command_delayed_at_end={} "
        "delay_overflow={} paced_timeouts={} paced_resends={} watchdog_trips={} estop_presses={} late_ticks={} "
        "step_us_median={:.0f} step_us_p99={:.0f} step_us_max={:.0f} tick_late_us_p99={:.0f} commands: {}",
        options.paced ? "paced" : "realtime", s.periods, wall_s, s.sensor_sent, s.sensor_lost, s.send_errors,
        s.command_received, s.command_lost, inbound.size(), s.delay_overflow, s.paced_timeouts, s.paced_resends, s.watchdog_trips, s.estop_presses, s.late_ticks,
        step_time.percentile_us(0.5), step_time.percentile_us(0.99), step_time.max_us(), lateness.percentile_us(0.99),
        s.commands.to_string());
  }

  const model::TrepModel model;
  const DeviceConfig device;  // the supervisor holds a reference to this copy
  const EmulatorConfig config;
  const EmulatorOptions options;
  UdpLink link;
  plant_sim::SimbodyPlant plant;
  DriveSupervisor supervisor;
  AnswerCheck answers;
  Receiver<CommandPacket> commands;
  AppliedLog log;
  DelayLine outbound, inbound;
  DurationHistogram step_time, lateness;
  EmulatorStats stats;

  const std::int64_t period_ns;
  const std::uint64_t clock_start_ns;
  const std::int64_t delay_ns;
  int substeps = 1;
  std::uint64_t max_periods = 0;
  std::mt19937_64 noise_rng, loss_rng;
  std::normal_distribution<double> normal{0.0, 1.0};
  std::bernoulli_distribution loss;
  std::array<std::uint8_t, kMaxDatagramSize> rx{};
  SensorBytes tx{};
  std::uint64_t answered_seq = 0, estop_presses_seen = 0;
  bool estop_at_done = false, torque_limited = false;
  double wall_s = 0;
};

RobotEmulator::RobotEmulator(const model::TrepModel& model, const DeviceConfig& device, const EmulatorConfig& config,
                             const EmulatorOptions& options)
    : impl_(std::make_unique<Impl>(model, device, config, options)) {}

RobotEmulator::~RobotEmulator() = default;
const Endpoint& RobotEmulator::local() const { return impl_->link.local(); }
void RobotEmulator::run() { impl_->run(); }
const EmulatorStats& RobotEmulator::stats() const { return impl_->stats; }
std::string RobotEmulator::summary() const { return impl_->summary(); }

}  // namespace trep::hw_bridge
