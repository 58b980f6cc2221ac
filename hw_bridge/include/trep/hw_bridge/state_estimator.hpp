#pragma once
// The bridge's state estimate (PROTOCOL.md "What the bridge publishes"): q and x_b are the sensor
// packet's measurement, unfiltered; dq, x_b', q'' and (without an accelerometer) x_b'' come from a
// fixed-lag least-squares polynomial fit over the last few samples of each channel, evaluated a
// fixed number of periods before the newest sample. That lag is the estimate's delay, exact for
// motion that is a polynomial of the fit's degree over the window. The fit uses the samples' true
// times (seq), so lost packets make a longer interval, not an error.
#include <array>
#include <cstdint>
#include <string>

#include "trep/hw_bridge/conversions.hpp"
#include "trep/model/model.hpp"

namespace trep::config {
class Node;
}

namespace trep::hw_bridge {

// One derivative's fit: a polynomial of `degree` through the samples of the last `window_periods`
// periods (the newest included), its derivative taken `lag_periods` before the newest sample.
struct PolynomialFitConfig {
  int window_periods = 0;
  int degree = 0;
  int lag_periods = 0;  // the delay of this estimate [periods]
};

struct StateEstimatorConfig {
  static constexpr int kMaxWindowPeriods = 255;
  static constexpr int kMaxDegree = 4;
  // Defaults measured on the Simbody plant with the emulator's sensors (tests/hw_bridge/
  // test_state_estimator.cpp, PROTOCOL.md): rates 3 ms late, accelerations 15 ms late.
  PolynomialFitConfig rate{25, 3, 3};
  PolynomialFitConfig acceleration{51, 4, 15};
  bool use_accelerometer = true;  // x_b'' from the accelerometer when the sensor packet carries one

  // Throws std::invalid_argument naming the field ("acceleration.degree: must be in [2, 4], got 1").
  void validate() const;
};

struct EstimatedState {
  std::uint64_t seq = 0;              // the measurement's
  double robot_time_s = 0;
  model::RobotState state;            // q, base_x: the measurement (unfiltered); dq, base_dx: estimates
  model::Vec3 ddq_rad_s2 = model::Vec3::Zero();  // estimate
  double base_ddx_m_s2 = 0;           // accelerometer if present, else estimate
  bool base_ddx_measured = false;     // base_ddx_m_s2 is this packet's accelerometer reading
  // False while too few samples are in the window (after reset or an outage): the estimate is
  // then the last valid one (0 after reset).
  bool rates_valid = false;
  bool accelerations_valid = false;
};

class StateEstimator {
 public:
  // Throws std::invalid_argument on a config that fails validate() or period_s <= 0.
  StateEstimator(const StateEstimatorConfig& config, double period_s);
  // Forgets every sample; rates and accelerations 0 (not valid) until the windows fill again.
  void reset(const Measurement& first);
  // One sensor packet; a seq gap (lost packets) is a longer interval (dt = gap * period). Real-time safe: no allocation, no throw.
  // The first call, or a seq not above the previous one (a robot restart), resets. A sample with a
  // non-finite angle or deflection is passed through in `state` but left out of the fits.
  const EstimatedState& update(const Measurement& m);
  const EstimatedState& estimate() const { return out_; }

  // Delay of each estimate, in periods (for the docs and the bridge's status).
  double rate_delay_periods() const;           // dq and base_dx
  double acceleration_delay_periods() const;   // ddq, and base_ddx without the accelerometer
  double base_acceleration_delay_periods() const;  // 0 while the accelerometer is used
  const StateEstimatorConfig& config() const { return config_; }

 private:
  static constexpr int kChannels = 4;  // q1, q2, q3, x_b
  static constexpr int kCapacity = StateEstimatorConfig::kMaxWindowPeriods + 1;
  using Sample = std::array<double, kChannels>;

  // Derivative `order` of each channel's fit at the fit's lag; false if the window has too few samples.
  bool fit(const PolynomialFitConfig& fit, int order, Sample& out) const;
  void push(std::int64_t k, const Sample& values);

  StateEstimatorConfig config_;
  double period_s_;
  // Ring of the newest samples: period index (seq since reset) and values.
  std::array<std::int64_t, kCapacity> k_{};
  std::array<Sample, kCapacity> values_{};
  int head_ = 0, count_ = 0;  // head_: the newest
  std::int64_t k_newest_ = 0;
  std::uint64_t last_seq_ = 0;
  bool started_ = false;
  EstimatedState out_;
};

// The optional `estimator:` section of device.yaml (`root` is the file's top level); defaults
// for every key not given, and without the section. Keys: rate and acceleration, each
// {window_periods, degree, lag_periods}, and use_accelerometer. Throws config::ConfigError naming
// the key ("device.yaml: estimator.rate.lag_periods: must be an integer in [0, 24], got 30").
StateEstimatorConfig parse_state_estimator_config(const config::Node& node);
StateEstimatorConfig load_state_estimator_config(const std::string& device_yaml_path);

}  // namespace trep::hw_bridge
