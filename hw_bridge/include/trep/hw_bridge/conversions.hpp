#pragma once
// Counts to SI and back with DeviceConfig's scales (PROTOCOL.md "Scales"), the bridge's limits on
// the rates it sends, and the two steps before motion: taring the strain gauge and homing.
// Everything here is allocation-free and never throws: it runs in the 1 kHz loop.
#include <cstdint>

#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/protocol.hpp"
#include "trep/model/model.hpp"

namespace trep::hw_bridge {

// A sensor packet in SI units.
struct Measurement {
  std::uint64_t seq = 0;
  std::uint64_t robot_time_ns = 0;
  double robot_time_s = 0;
  model::Vec3 q_rad = model::Vec3::Zero();
  double base_x_m = 0;
  bool gauge_saturated = false;  // reading at an ADC end: the deflection may be larger than base_x_m
  bool has_base_ddx = false;
  double base_ddx_m_s2 = 0;
};

Measurement measure(const SensorPacket& packet, const DeviceConfig& config) noexcept;

// Bits of limit_violations().
namespace violation {
inline constexpr std::uint8_t joint(int j) { return static_cast<std::uint8_t>(1u << j); }  // outside [q_min, q_max]
inline constexpr std::uint8_t kBase = 1u << 3;             // |base_x_m| > base_x_max_m
inline constexpr std::uint8_t kGaugeSaturated = 1u << 4;   // the deflection is not measurable
}  // namespace violation
std::uint8_t limit_violations(const Measurement& m, const DeviceConfig& config) noexcept;

// The rates the bridge may send: each clipped to +-dq_max, motion further outside [q_min, q_max]
// set to 0, a non-finite rate set to 0 with its joint disabled in `enable_bits`. Returns the
// joints it changed (bit j).
std::uint8_t limit_rates(const model::Vec3& dq_rad_s, const model::Vec3& q_rad, const DeviceConfig& config,
                         model::Vec3& dq_out_rad_s, std::uint8_t& enable_bits) noexcept;

// The command answering `answering`: rates through limit_rates, the sensor's seq and time echoed.
// `limited_joints` (optional) receives limit_rates' result.
CommandPacket to_command(std::uint64_t seq, const Measurement& answering, const model::Vec3& dq_rad_s,
                         std::uint8_t enable_bits, const DeviceConfig& config,
                         std::uint8_t* limited_joints = nullptr) noexcept;

// The robot side (the emulator; tests): value -> counts, rounded, clipped to [min_counts, max_counts].
std::int32_t quantize(double value, double counts_per_unit, double offset_counts, std::int32_t min_counts,
                      std::int32_t max_counts) noexcept;
std::int32_t encoder_counts(double q_rad, int joint, const DeviceConfig& config) noexcept;
// `offset_counts` is the robot's true offset (the bridge only knows its tare); noise in counts.
std::int32_t gauge_counts(double base_x_m, double offset_counts, double noise_counts, const DeviceConfig& config) noexcept;
std::int32_t accel_counts(double base_ddx_m_s2, const DeviceConfig& config) noexcept;

// Mean of the first `samples` gauge readings with the arm at rest: the offset to put into
// DeviceConfig::gauge_offset_counts. A saturated reading spoils the tare (saturated()).
class GaugeTare {
 public:
  explicit GaugeTare(std::uint32_t samples) : samples_(samples) {}
  void add(std::int32_t raw_counts, const DeviceConfig& config) noexcept;
  bool done() const { return n_ >= samples_; }
  bool saturated() const { return saturated_; }
  double offset_counts() const { return mean_; }
  double noise_counts() const;  // sample standard deviation of the readings

 private:
  std::uint32_t samples_;
  std::uint32_t n_ = 0;
  double mean_ = 0, m2_ = 0;  // Welford's running mean and squared deviations
  bool saturated_ = false;
};

// The bridge's e-stop latch (PROTOCOL.md section 9): set by the robot's e-stop input or its
// ESTOP_LATCHED bit, or by press() (an operator's stop); cleared only by reset(), which refuses
// while the robot still reports either.
class EstopLatch {
 public:
  void update(const SensorPacket& packet) noexcept {
    robot_stopped_ = packet.estop_pressed || (packet.amplifier_status & amp_status::kEstopLatched) != 0;
    latched_ = latched_ || robot_stopped_;
  }
  void press() noexcept { latched_ = true; }
  bool reset() noexcept {
    if (robot_stopped_) return false;
    latched_ = false;
    return true;
  }
  bool latched() const { return latched_; }

 private:
  bool latched_ = false, robot_stopped_ = false;
};

// One homing period toward q_target: rates = homing_gain * error, scaled down together so no
// joint exceeds homing_max_rate (a straight line in joint space: within the limits when both
// ends are), and changed by at most homing_max_accel * dt from `previous_rad_s` (gentle on the
// flexible base). Zero once homed().
model::Vec3 homing_rates(const model::Vec3& q_rad, const model::Vec3& q_target_rad, const model::Vec3& previous_rad_s,
                         double dt_s, const DeviceConfig& config) noexcept;
bool homed(const model::Vec3& q_rad, const model::Vec3& q_target_rad, const DeviceConfig& config) noexcept;
bool within_joint_limits(const model::Vec3& q_rad, const DeviceConfig& config) noexcept;

}  // namespace trep::hw_bridge
