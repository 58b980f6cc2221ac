#pragma once
// The robot as the bridge sees it (hw_bridge/device.yaml, PROTOCOL.md "Scales"): addresses,
// timing, sensor scales and offsets, safety limits, taring and homing. Validated once at start;
// every error is one line naming the key ("device.yaml: gauge.counts_per_m: must be > 0, got 0").
#include <array>
#include <cstdint>
#include <initializer_list>
#include <string>

#include "trep/hw_bridge/udp_link.hpp"
#include "trep/model/model.hpp"

namespace trep::config {
class Node;
}

namespace trep::hw_bridge {

struct DeviceConfig {
  // transport
  Endpoint robot{0x7F000001, 30500};      // the robot's I/O computer: sends sensor packets from here
  Endpoint bridge{0x7F000001, 30501};     // the bridge binds this; the robot sends to it (port 0: ephemeral)
  bool allow_remote = false;              // addresses off loopback (a real robot network)
  double receive_timeout_s = 0.1;         // the bridge's limit for silence from the robot
  std::uint32_t watchdog_periods = 10;    // the robot stops after this many periods without a command
  std::uint32_t max_answer_age_periods = 3;  // a command answers one of the robot's last N sensor packets

  // encoders: q_rad = (counts - zero_offset_counts) / counts_per_rad
  std::array<double, 3> encoder_counts_per_rad{};
  std::array<std::int32_t, 3> encoder_zero_offset_counts{};
  // strain gauge: base_x_m = (counts - offset_counts) / counts_per_m; readings at the ADC's ends
  // are saturated (the deflection is beyond the range)
  double gauge_counts_per_m = 0;
  double gauge_offset_counts = 0;         // tared at run time (GaugeTare), this is the start value
  std::int32_t gauge_adc_min_counts = -32768;
  std::int32_t gauge_adc_max_counts = 32767;
  // accelerometer (optional): base_ddx_m_s2 = (counts - offset_counts) / counts_per_m_s2
  bool accelerometer = false;
  double accel_counts_per_m_s2 = 1000;
  double accel_offset_counts = 0;

  // limits (defaults: the model's), checked by the bridge and by the emulated robot
  model::Vec3 q_min_rad = model::Vec3::Zero();
  model::Vec3 q_max_rad = model::Vec3::Zero();
  model::Vec3 dq_max_rad_s = model::Vec3::Zero();
  double base_x_max_m = 0.008;

  // taring and homing before motion
  std::uint32_t tare_samples = 500;
  double homing_max_rate_rad_s = 0.2;
  double homing_max_accel_rad_s2 = 1.0;
  double homing_gain_1_s = 2.0;
  double homing_tolerance_rad = 0.001;

  // The deflection the gauge can still measure: the nearer ADC end from the offset, in metres.
  double gauge_range_m() const;
};

// Where the launcher puts a domain's emulated robot: its UDP port 31000 + 4 domain on loopback, the
// bridge's one more (below the ephemeral range), so graphs on different domains never share them.
Endpoint emulated_robot_endpoint(int domain_id);
Endpoint emulated_bridge_endpoint(int domain_id);

// Reads and validates the device YAML; limits not given come from `model_limits`.
// Throws config::ConfigError naming the file and key.
DeviceConfig load_device_config(const std::string& path, const model::Limits& model_limits);
DeviceConfig parse_device_config(const config::Node& root, const model::Limits& model_limits);

// Node::expect_only (unknown and duplicate keys), kept for the callers that name it.
void expect_keys(const config::Node& map, std::initializer_list<const char*> allowed);
// A finite number / an integer in [min, max]; otherwise ConfigError naming the key and the range.
double number_in(const config::Node& n, double min, double max);
long integer_in(const config::Node& n, long min, long max);

}  // namespace trep::hw_bridge
