#pragma once
// A run of the Simbody plant in velocity mode (the real TREP-R's joint rate servo) sampled every
// period as trep_robot_emulator does: encoders rounded to counts, the gauge with its noise and
// rounding, the accelerometer with its noise, from the same seeded stream in the same order.
// The truth of each sample sits beside its measurement, for the estimators' tests.
#include <cstdint>
#include <vector>

#include "trep/hw_bridge/conversions.hpp"
#include "trep/model/model.hpp"

namespace trep::test_support {

enum class SensorMotion {
  Scenario,  // the circle scenario under pivs_velocity, closed on the measured q and x_b
  Sines,     // open loop: each joint rate a sum of three sinusoids (0.4-6 Hz), smooth from rest
};

struct SensorRunOptions {
  SensorMotion motion = SensorMotion::Scenario;
  int periods = 4000;
  std::uint64_t seed = 1;          // emulator.yaml's
  double gauge_noise_counts = 2.0; // emulator.yaml's
  double accel_noise_m_s2 = 0.01;  // emulator.yaml's
};

struct SensorSample {
  model::RobotState truth;                 // exact, at the sample instant t_k
  model::Vec4 ddz = model::Vec4::Zero();   // exact [x_b'', q''] at t_k^- (generalized_acceleration())
  hw_bridge::Measurement measured;         // the sensor packet in SI (bridge side, gauge tared exactly)
};

std::vector<SensorSample> sensor_run(const SensorRunOptions& options);

// The device file's scales (hw_bridge/device.yaml), the accelerometer present.
const hw_bridge::DeviceConfig& sensor_device();

}  // namespace trep::test_support
