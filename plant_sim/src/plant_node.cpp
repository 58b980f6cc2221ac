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

// One control period at a time: publish state k, apply the command answering k, step. Shared by
// both clock modes; in lockstep it runs inside the command listener (one thread hop less).
class PlantLoop {
 public:
  PlantLoop(const model::TrepModel& model, const PlantNodeOptions& options, std::uint64_t steps,
            dds::Writer<PlantState, PlantStatePubSubType>& writer)
      : plant_(model.params, options.sim), period_s_(model.control_period_s), steps_(steps), writer_(writer) {
    plant_.reset(options.initial);
  }

  std::uint64_t period() const { return k_; }
  bool finished() const { return k_ >= steps_; }

  void publish_state() {
    msg_.seq(k_);
    msg_.stamp_s(plant_.time_s());
    convert::fill_plant_state(plant_.state(), msg_);
    const model::Vec4 ddz = plant_.generalized_acceleration();
    msg_.base_ddx_m_s2(ddz[0]);
    msg_.ddq({ddz[1], ddz[2], ddz[3]});
    msg_.tau_applied(convert::to_array(tau_applied_));
    msg_.torque_limited(torque_limited_);
    msg_.late_commands(late_);
    if (!writer_.write(msg_)) throw std::runtime_error(fmt::format("cannot write state {}", k_));
  }

  // `cmd` answers the current period, or is null when it did not arrive in time (hold).
  void apply_and_step(const JointCommand* cmd) {
    if (cmd == nullptr) {
      ++late_;
    } else {
      const model::Vec3 value = convert::to_vec3(cmd->mode() == COMMAND_VELOCITY ? cmd->dq_ref() : cmd->tau());
      if (value.allFinite()) {
        velocity_mode_ = cmd->mode() == COMMAND_VELOCITY;
        (velocity_mode_ ? dq_ref_held_ : tau_held_) = value;
      } else {
        spdlog::warn("command {}: non-finite {} ignored, previous command held", k_,
                     cmd->mode() == COMMAND_VELOCITY ? "joint rate" : "torque");
      }
    }
    // Velocity commands go through the plant's joint rate servo (the real TREP-R is velocity-servoed).
    tau_applied_ = velocity_mode_ ? plant_.step_velocity(dq_ref_held_, period_s_) : plant_.step(tau_held_, period_s_);
    torque_limited_ = plant_.last_torque_limited();
    if (torque_limited_) ++limited_periods_;
    ++k_;
  }

  std::string summary(double wall_s) const {
    return fmt::format("{} {} steps in {:.3f} s wall (real-time factor {:.2f}); late commands {}; torque-limited periods {}",
                       finished() ? "completed" : "interrupted after", k_, wall_s,
                       k_ * period_s_ / std::max(wall_s, 1e-9), late_, limited_periods_);
  }

 private:
  SimbodyPlant plant_;
  const double period_s_;
  const std::uint64_t steps_;
  dds::Writer<PlantState, PlantStatePubSubType>& writer_;
  PlantState msg_;
  model::Vec3 tau_held_ = model::Vec3::Zero();
  model::Vec3 dq_ref_held_ = model::Vec3::Zero();
  bool velocity_mode_ = false;
  model::Vec3 tau_applied_ = model::Vec3::Zero();
  bool torque_limited_ = false;
  std::uint64_t k_ = 0, late_ = 0, limited_periods_ = 0;
};

// Lockstep: each command answering the current state steps the plant and publishes the next state
// from the listener thread; the main thread only watches for completion, errors and stalls.
class LockstepDriver {
 public:
  explicit LockstepDriver(PlantLoop& loop) : loop_(loop) {}

  void start() {
    std::lock_guard<std::mutex> lock(mutex_);
    started_ = true;
    progress_ = Clock::now();
    loop_.publish_state();
  }

  void on_command(const JointCommand& cmd) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!started_ || done_ || cmd.seq() != loop_.period()) return;  // stale or not ours
      try {
        loop_.apply_and_step(&cmd);
        if (loop_.finished()) {
          done_ = true;
        } else {
          loop_.publish_state();
        }
      } catch (const std::exception& e) {
        error_ = e.what();
        done_ = true;
      }
      progress_ = Clock::now();
    }
    changed_.notify_all();
  }

  // Returns when the run is complete or shutdown was requested; throws on errors and stalls.
  void wait(double command_timeout_s) {
    const auto stall = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(command_timeout_s));
    std::unique_lock<std::mutex> lock(mutex_);
    while (!done_ && !Shutdown::requested()) {
      changed_.wait_for(lock, std::chrono::milliseconds(50));
      if (!done_ && Clock::now() - progress_ > stall)
        throw std::runtime_error(
            fmt::format("no command answering state {} within {} s", loop_.period(), command_timeout_s));
    }
    done_ = true;  // a late command after shutdown must not step any more
    if (!error_.empty()) throw std::runtime_error(error_);
  }

 private:
  PlantLoop& loop_;
  std::mutex mutex_;
  std::condition_variable changed_;
  bool started_ = false, done_ = false;
  std::string error_;
  Clock::time_point progress_;
};

}  // namespace

ClockMode parse_clock_mode(const std::string& name) {
  if (name == "lockstep") return ClockMode::Lockstep;
  if (name == "realtime") return ClockMode::Realtime;
  throw std::invalid_argument("unknown clock mode '" + name + "' (known: lockstep, realtime)");
}

int run_plant_node(const model::TrepModel& model, const PlantNodeOptions& options, const dds::DdsOptions& dds_options) {
  const double period_s = model.control_period_s;
  const std::uint64_t steps = options.duration_s > 0 ? static_cast<std::uint64_t>(std::llround(options.duration_s / period_s))
                                                     : model.scenario_periods();
  const bool lockstep = options.clock == ClockMode::Lockstep;

  dds::Participant participant("trep_plant_sim", dds_options);
  dds::Writer<PlantState, PlantStatePubSubType> state_writer(participant, dds::kPlantStateTopic,
                                                             dds::kStreamWriterProfile);
  PlantLoop loop(model, options, steps, state_writer);
  LockstepDriver lockstep_driver(loop);
  CommandMailbox mailbox;
  dds::Reader<JointCommand, JointCommandPubSubType> command_reader(
      participant, dds::kCommandTopic, dds::kStreamReaderProfile, [&](const JointCommand& cmd, const auto&) {
        if (lockstep) {
          lockstep_driver.on_command(cmd);
        } else {
          mailbox.put(cmd);
        }
      });

  const auto start_timeout = std::chrono::milliseconds(std::llround(options.start_timeout_s * 1000));
  spdlog::info("waiting for {} state reader(s) and a command writer", options.expect_state_readers);
  if (!state_writer.wait_for_readers(options.expect_state_readers, start_timeout))
    throw std::runtime_error(fmt::format("{} of {} expected readers of {} matched within {} s", state_writer.matched(),
                                         options.expect_state_readers, dds::kPlantStateTopic, options.start_timeout_s));
  if (!command_reader.wait_for_writers(1, start_timeout))
    throw std::runtime_error(fmt::format("no writer of {} matched within {} s", dds::kCommandTopic,
                                         options.start_timeout_s));
  spdlog::info("graph matched: running {} steps of {} s ({})", steps, period_s, lockstep ? "lockstep" : "realtime");

  const auto wall_start = Clock::now();
  if (lockstep) {
    lockstep_driver.start();
    lockstep_driver.wait(options.command_timeout_s);
  } else {
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s));
    JointCommand cmd;
    while (!loop.finished() && !Shutdown::requested()) {
      const Clock::time_point tick = wall_start + static_cast<Clock::rep>(loop.period()) * period;
      std::this_thread::sleep_until(tick);
      loop.publish_state();
      const auto deadline = tick + std::chrono::duration_cast<Clock::duration>(period * options.deadline_fraction);
      const bool on_time = mailbox.wait_for_seq(loop.period(), deadline, cmd);
      if (Shutdown::requested()) break;
      loop.apply_and_step(on_time ? &cmd : nullptr);
    }
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  // Readers must hold every state before this process (and its writer history) goes away.
  state_writer.wait_for_acknowledgments(std::chrono::seconds(5));
  spdlog::info("{}", loop.summary(wall_s));
  return 0;
}

}  // namespace trep::plant_sim
