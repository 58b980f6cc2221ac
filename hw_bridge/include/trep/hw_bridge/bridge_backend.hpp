#pragma once
// The robot behind the plant seam: TREP-R's I/O computer over the device protocol (PROTOCOL.md).
// The robot is the clock: advance() waits for its next sensor packet, write() answers the current
// one. Before the run (activate) it finds the robot, re-arms it, tares the strain gauge and homes
// the arm to the plan's start posture, slowly and within limits. Takes joint rate commands only.
// Its own safety, on top of the driver's watchdog: joint, base-deflection and saturated-gauge
// limits, the robot's e-stop input and stop(), all latching; a robot silent for
// receive_timeout_s is a fault. Its state machine and loop statistics are in status().
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <cstdint>
#include <mutex>
#include <string>

#include "trep/components/duration_histogram.hpp"
#include "trep/hw_bridge/conversions.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/protocol.hpp"
#include "trep/hw_bridge/state_estimator.hpp"
#include "trep/hw_bridge/udp_link.hpp"
#include "trep/plant/backend.hpp"

namespace trep::hw_bridge {

enum class BridgeState { Idle, Ready, Running, Fault, Estop };
const char* to_string(BridgeState state);

struct BridgeOptions {
  DeviceConfig device;
  StateEstimatorConfig estimator;               // device.yaml's estimator section
  double period_s = 1e-3;
  model::Vec3 home_q_rad = model::Vec3::Zero();  // the plan's start posture (the model's initial q)
  double connect_timeout_s = 30;                 // for the robot's first sensor packet
  double settle_s = 0.5;                         // held at rest after homing, before the run
  double paced_receive_timeout_s = 5;            // a paced robot's silence limit (its steps take what they take)
};

// Fills `options` for `model`'s robot from its device YAML (addresses, scales, limits, the
// estimator), at the model's control period, homing to its initial posture; the timeouts and the
// settle stay as they are. Throws naming the file and key.
void load_bridge_device(BridgeOptions& options, const model::TrepModel& model, const std::string& device_file);

// What trep/bridge/status carries; copied out under a lock, so any thread may read it.
struct BridgeStatusSnapshot {
  std::uint64_t version = 0;  // changes with every update
  BridgeState state = BridgeState::Idle;
  std::string reason = "starting";
  double stamp_s = 0;
  bool device_paced = false;
  bool estop_latched = false;
  bool safe_stop = false;
  std::uint64_t periods = 0;
  double period_mean_us = 0, jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;
  double latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;
  std::uint64_t watchdog_trips = 0;
  std::uint64_t packets_accepted = 0, packets_rejected = 0, packets_lost = 0;
  std::uint64_t packets_skipped = 0;  // valid, but newer ones were already queued: not answered
  std::string rejected_by_class;
  std::uint64_t robot_rejected_commands = 0;
};

class BridgeBackend : public plant::Backend {
 public:
  explicit BridgeBackend(const BridgeOptions& options);
  ~BridgeBackend() override;

  plant::Capabilities capabilities() const override;
  plant::Status configure() override;   // binds, waits for the robot's first packet
  plant::Status activate() override;    // re-arm, tare, homing, settle
  plant::Status read(plant::Sample& out) override;
  plant::Status write(const plant::Command& command) override;
  plant::Status advance() override;     // the robot's next valid sensor packet, within receive_timeout_s
  plant::Status deactivate() override;  // answers with zero rate and enable off, then goes idle
  std::string last_error() const override;

  // The e-stop of trep/bridge/estop (any thread): latches at the next period; reset_estop() clears
  // it there once the robot's own input is released and re-armed (else the reset is refused and
  // logged). A reset does not resume a run: the driver's safe stop stays latched.
  void estop(const std::string& source);
  void reset_estop(const std::string& source);

  BridgeStatusSnapshot status() const;
  // Waits until status() changes from `version` or `timeout` passes.
  bool wait_status_change(std::uint64_t version, std::chrono::milliseconds timeout) const;
  std::string summary() const;

 private:
  using Clock = std::chrono::steady_clock;
  enum class Receive { Packet, Timeout, Shutdown, Error };

  // The next valid sensor packet within `timeout` (invalid ones counted and dropped).
  Receive receive(std::chrono::nanoseconds timeout);
  // Takes every sensor packet already queued, the newest becoming the current one; how many.
  std::uint64_t drain();
  // The newest sensor packet already queued (stale ones are answered by nobody), or wait for one.
  Receive receive_newest(std::chrono::nanoseconds timeout);
  bool answer(const model::Vec3& dq_rad_s, std::uint8_t enable_bits);
  // Before the run: answers every packet with `rate(m)` until `done(m)` or `timeout_s`.
  template <class Rate, class Done>
  plant::Status serve(const char* what, double timeout_s, Rate rate, Done done);
  void transition(BridgeState state, const std::string& reason);
  void publish_stats(bool force);
  plant::Status fail(BridgeState state, const std::string& reason);
  double silence_timeout_s() const { return paced_ ? options_.paced_receive_timeout_s : device_.receive_timeout_s; }
  void handle_reset();

  BridgeOptions options_;
  DeviceConfig& device_;
  std::unique_ptr<UdpLink> link_;
  Receiver<SensorPacket> sensors_;
  std::array<std::uint8_t, kMaxDatagramSize> buffer_{};
  SensorPacket packet_;
  Measurement measurement_;
  Clock::time_point arrival_{};
  std::uint64_t command_seq_ = 0;
  std::uint64_t answered_seq_ = 0;  // the sensor packet answered last
  bool paced_ = false;
  bool have_packet_ = false;

  // Rates and accelerations from the measured angles and deflection, fed every packet (also
  // before the run, so its windows are full at the first state).
  StateEstimator estimator_;
  Measurement previous_measurement_;

  BridgeState state_ = BridgeState::Idle;  // the loop's copy of status_.state
  EstopLatch estop_latch_;
  std::atomic<bool> estop_requested_{false}, reset_requested_{false};
  bool estop_reported_ = false;
  std::string reset_source_;
  bool limit_latched_ = false;
  bool watchdog_seen_ = false;
  bool safe_stop_ = false;
  std::uint64_t periods_ = 0, watchdog_trips_ = 0, overrun_packets_ = 0;
  bool stats_frozen_ = false;  // after the run: the stop's answers are not loop statistics
  DurationHistogram jitter_, latency_;
  double interval_sum_us_ = 0;
  std::uint64_t intervals_ = 0;

  mutable std::mutex status_mutex_;
  mutable std::condition_variable status_changed_;
  BridgeStatusSnapshot status_;
  std::string error_;
};

}  // namespace trep::hw_bridge
