#include "trep/plant_sim/plant_node.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <trepPubSubTypes.h>

#include <cmath>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "trep/components/convert.hpp"
#include "trep/components/shutdown.hpp"

namespace trep::plant_sim {
namespace {

using Clock = std::chrono::steady_clock;

// The newest command, handed from the DDS listener thread to the stepping loop.
class CommandMailbox {
 public:
  void put(const JointCommand& cmd) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (has_ && cmd.seq() < latest_.seq()) return;  // stale: an answer to an older state
      latest_ = cmd;
      has_ = true;
    }
    arrived_.notify_all();
  }
  // Waits until the command answering `seq` is here (or `deadline`/shutdown); copies it out.
  bool wait_for_seq(std::uint64_t seq, Clock::time_point deadline, JointCommand& out) {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!(has_ && latest_.seq() >= seq)) {
      if (Shutdown::requested()) return false;
      // Short waits so a shutdown request is seen promptly.
      const auto next = std::min(deadline, Clock::now() + std::chrono::milliseconds(50));
      arrived_.wait_until(lock, next);
      if (Clock::now() >= deadline && !(has_ && latest_.seq() >= seq)) return false;
    }
    out = latest_;
    return latest_.seq() == seq;
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  JointCommand latest_;
  bool has_ = false;
};

}  // namespace

ClockMode parse_clock_mode(const std::string& name) {
  if (name == "lockstep") return ClockMode::Lockstep;
  if (name == "realtime") return ClockMode::Realtime;
  throw std::invalid_argument("unknown clock mode '" + name + "' (known: lockstep, realtime)");
}

int run_plant_node(const model::TrepModel& model, const PlantNodeOptions& options, const dds::DdsOptions& dds_options) {
  const double period_s = model.control_period_s;
  const double duration_s = options.duration_s > 0 ? options.duration_s : model.circle.duration_s + model.circle.hold_s;
  const auto steps = static_cast<std::uint64_t>(std::llround(duration_s / period_s));
  SimbodyPlant plant(model.params, options.sim);
  plant.reset(options.initial);

  dds::Participant participant("trep_plant_sim", dds_options);
  dds::Writer<PlantState, PlantStatePubSubType> state_writer(participant, dds::kPlantStateTopic,
                                                             dds::kStreamWriterProfile);
  CommandMailbox mailbox;
  dds::Reader<JointCommand, JointCommandPubSubType> command_reader(
      participant, dds::kCommandTopic, dds::kStreamReaderProfile,
      [&](const JointCommand& cmd, const auto&) { mailbox.put(cmd); });

  const auto start_timeout = std::chrono::milliseconds(std::llround(options.start_timeout_s * 1000));
  spdlog::info("waiting for {} state reader(s) and a command writer", options.expect_state_readers);
  if (!state_writer.wait_for_readers(options.expect_state_readers, start_timeout))
    throw std::runtime_error(fmt::format("{} of {} expected readers of {} matched within {} s", state_writer.matched(),
                                         options.expect_state_readers, dds::kPlantStateTopic, options.start_timeout_s));
  if (!command_reader.wait_for_writers(1, start_timeout))
    throw std::runtime_error(fmt::format("no writer of {} matched within {} s", dds::kCommandTopic,
                                         options.start_timeout_s));
  spdlog::info("graph matched: running {} steps of {} s ({})", steps, period_s,
               options.clock == ClockMode::Lockstep ? "lockstep" : "realtime");

  PlantState msg;
  JointCommand cmd;
  model::Vec3 tau_held = model::Vec3::Zero();
  model::Vec3 tau_applied = model::Vec3::Zero();
  bool torque_limited = false;
  std::uint64_t late = 0, limited_periods = 0, k = 0;
  const auto wall_start = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s));
  for (; k < steps && !Shutdown::requested(); ++k) {
    const Clock::time_point tick = wall_start + static_cast<Clock::rep>(k) * period;
    if (options.clock == ClockMode::Realtime) std::this_thread::sleep_until(tick);
    msg.seq(k);
    msg.stamp_s(plant.time_s());
    convert::fill_plant_state(plant.state(), msg);
    msg.base_ddx_m_s2(plant.base_acceleration_m_s2());
    msg.tau_applied(convert::to_array(tau_applied));
    msg.torque_limited(torque_limited);
    msg.late_commands(late);
    if (!state_writer.write(msg)) throw std::runtime_error(fmt::format("cannot write state {}", k));

    const Clock::time_point deadline =
        options.clock == ClockMode::Lockstep
            ? Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.command_timeout_s))
            : tick + std::chrono::duration_cast<Clock::duration>(period * options.deadline_fraction);
    const bool on_time = mailbox.wait_for_seq(k, deadline, cmd);
    if (Shutdown::requested()) break;
    if (on_time) {
      if (cmd.mode() != COMMAND_TORQUE)
        throw std::runtime_error(fmt::format("command {}: velocity mode is not supported by plant_sim", k));
      const model::Vec3 tau = convert::to_vec3(cmd.tau());
      if (tau.allFinite()) {
        tau_held = tau;
      } else {
        spdlog::warn("command {}: non-finite torque ignored, previous torque held", k);
      }
    } else if (options.clock == ClockMode::Lockstep) {
      throw std::runtime_error(fmt::format("no command answering state {} within {} s", k, options.command_timeout_s));
    } else {
      ++late;
    }
    tau_applied = plant.step(tau_held, period_s);
    torque_limited = plant.last_torque_limited();
    if (torque_limited) ++limited_periods;
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  // Readers must hold every state before this process (and its writer history) goes away.
  state_writer.wait_for_acknowledgments(std::chrono::seconds(5));
  spdlog::info("{} {} steps in {:.3f} s wall (real-time factor {:.2f}); late commands {}; torque-limited periods {}",
               k == steps ? "completed" : "interrupted after", k, wall_s, k * period_s / std::max(wall_s, 1e-9), late,
               limited_periods);
  return 0;
}

}  // namespace trep::plant_sim
