#include "sensor_run.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "test_model.hpp"
#include "trep/controller/laws.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/plant_sim/simbody_plant.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace trep::test_support {
namespace {
constexpr double kGaugeTrueOffsetCounts = 1234;  // emulator.yaml's; the bridge's tare removes it

// Open-loop joint rates [rad/s]: three sinusoids per joint, away from the 3 Hz base mode, faded in over 0.5 s.
model::Vec3 sine_rates(double t_s) {
  constexpr double kFrequencyHz[3][3] = {{0.4, 1.3, 4.1}, {0.7, 2.2, 5.3}, {0.5, 1.7, 6.1}};
  constexpr double kAmplitudeRadS[3] = {0.35, 0.6, 0.7};
  constexpr double kFadeInS = 0.5;
  model::Vec3 v = model::Vec3::Zero();
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i)
      v[j] += kAmplitudeRadS[j] / (i + 1) * std::sin(2 * M_PI * kFrequencyHz[j][i] * t_s + 0.7 * i + j);
  return std::min(1.0, t_s / kFadeInS) * v;
}
}  // namespace

const hw_bridge::DeviceConfig& sensor_device() {
  static const hw_bridge::DeviceConfig d = [] {
    hw_bridge::DeviceConfig c =
        hw_bridge::load_device_config(TREP_SOURCE_DIR "/hw_bridge/device.yaml", trep_model().params.limits);
    c.accelerometer = true;
    c.gauge_offset_counts = kGaugeTrueOffsetCounts;
    return c;
  }();
  return d;
}

std::vector<SensorSample> sensor_run(const SensorRunOptions& o) {
  const model::TrepModel& m = trep_model();
  const hw_bridge::DeviceConfig& dev = sensor_device();
  plant_sim::PlantOptions plant_options;
  plant_options.velocity_servo = m.velocity_servo;
  plant_sim::SimbodyPlant plant(m.params, plant_options);
  plant.reset(m.initial_state);
  const trajectory::Plan plan =
      trajectory::circle_scenario(model::tip_position(m.params, 0, m.initial_state.q), m.circle, m.circle.radius_m);
  const controller::LawParams law = controller::law_params(m);
  std::mt19937_64 noise_rng(o.seed);
  std::normal_distribution<double> normal{0.0, 1.0};
  controller::LawOutput out;
  std::vector<SensorSample> run;
  run.reserve(static_cast<std::size_t>(o.periods));
  for (int k = 0; k < o.periods; ++k) {
    const double t_s = k * m.control_period_s;
    SensorSample s;
    s.truth = plant.state();
    s.ddz = plant.generalized_acceleration();
    // As RobotEmulator::send_sensor: gauge noise, then accelerometer noise, from one stream.
    hw_bridge::SensorPacket p;
    p.flags = hw_bridge::sensor_flag::kAccelerometer;
    p.seq = static_cast<std::uint64_t>(k) + 1;
    p.robot_time_ns = static_cast<std::uint64_t>(std::llround((1000.0 + t_s) * 1e9));
    for (int j = 0; j < 3; ++j) p.encoder_counts[j] = hw_bridge::encoder_counts(s.truth.q[j], j, dev);
    p.gauge_counts = hw_bridge::gauge_counts(s.truth.base_x_m, kGaugeTrueOffsetCounts,
                                             o.gauge_noise_counts * normal(noise_rng), dev);
    p.accel_counts =
        hw_bridge::accel_counts(plant.base_acceleration_m_s2() + o.accel_noise_m_s2 * normal(noise_rng), dev);
    s.measured = hw_bridge::measure(p, dev);
    run.push_back(s);

    model::Vec3 rate;
    if (o.motion == SensorMotion::Sines) {
      rate = sine_rates(t_s);
    } else {
      // The velocity law reads positions only: the measured ones, as through the bridge.
      model::RobotState seen;
      seen.q = s.measured.q_rad;
      seen.base_x_m = s.measured.base_x_m;
      controller::compute_command(controller::Law::PivsVelocity, m.params, law, seen, s.measured.base_ddx_m_s2,
                                  trajectory::evaluate(plan, t_s), out);
      rate = out.dq_ref;
    }
    plant.step_velocity(rate, m.control_period_s);  // paced: the answer to packet k holds over [t_k, t_k+1]
  }
  return run;
}

}  // namespace trep::test_support
