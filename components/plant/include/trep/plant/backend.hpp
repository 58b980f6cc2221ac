#pragma once
// The plant seam: what the Simbody plant (plant_sim) and the robot bridge (hw_bridge) implement,
// in the spirit of ros2_control's hardware interface. The periodic driver (driver.hpp) owns the
// clock, the deadline and the watchdog and calls a backend once per control period:
//   configure -> activate -> { read -> [driver: publish, wait for the command] -> write -> advance }* -> deactivate
// No call throws inside the loop: each returns a Status, and last_error() says why after the fact.
#include <cstdint>
#include <string>

#include "trep/model/model.hpp"

namespace trep::plant {

using model::CommandMode;
using model::Vec3;

enum class Status { Ok, Timeout, Error };
const char* to_string(Status status);

// Why the driver holds the safe command: its watchdog, a command the plant cannot take, or a stop
// requested (by the plant itself, an e-stop, a limit).
// StartupWatchdog: no usable answer since the start within CommandGate's start-up allowance.
enum class StopReason { None, Watchdog, StartupWatchdog, UnsupportedMode, Requested };
const char* to_string(StopReason reason);

// The command held over one control period.
struct Command {
  CommandMode mode = CommandMode::Torque;
  Vec3 tau_nm = Vec3::Zero();        // torque mode
  Vec3 dq_ref_rad_s = Vec3::Zero();  // velocity mode: the drives' rate servo tracks it
  StopReason stop = StopReason::None;  // not None: this is the safe command of a latched stop, and why
};

// The plant at a period boundary t_k: what trep/plant/state carries.
struct Sample {
  double stamp_s = 0;                    // the plant's clock (simulated, or the robot's)
  model::RobotState state;               // q, x_b measured; rates exact (sim) or estimated (robot)
  double base_ddx_m_s2 = 0;              // at t_k^-, under the previous command
  Vec3 ddq_rad_s2 = Vec3::Zero();        // at t_k^-, under the previous command
  Vec3 tau_applied_nm = Vec3::Zero();    // over the previous period, after limits
  bool torque_limited = false;
  bool stop_requested = false;           // the plant itself needs the safe stop (a limit, an e-stop); latches
  std::uint32_t periods = 1;             // the plant's periods since the previous sample (> 1: a robot's packets skipped)
};

struct Capabilities {
  bool lockstep = false;         // advance() steps exactly one period on demand (a simulator, a paced device)
  bool paced_by_device = false;  // real time: advance() returns at the device's next period (the robot is the clock)
  bool torque = false;           // takes torque commands
  bool velocity = false;         // takes joint rate commands
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual Capabilities capabilities() const = 0;
  // Before the loop: may allocate and block (bounded).
  virtual Status configure() = 0;
  virtual Status activate() = 0;
  // Real-time safe from here to deactivate(): no allocation, bounded time.
  virtual Status read(Sample& out) = 0;              // the sample at the current boundary
  virtual Status write(const Command& command) = 0;  // held over the coming period
  virtual Status advance() = 0;                      // to the next boundary (simulate it, or wait for the device)
  // Leaves the plant stopped; called once after activate(), whether it succeeded or not, and
  // whatever happened in the loop.
  virtual Status deactivate() = 0;
  virtual std::string last_error() const = 0;
};

// The command a fault or the watchdog substitutes: zero joint rate in velocity mode, zero torque
// plus joint damping (model::safe_stop_torque) in torque mode.
Command safe_command(CommandMode mode, const model::ModelParams& params, const model::RobotState& state);

}  // namespace trep::plant
