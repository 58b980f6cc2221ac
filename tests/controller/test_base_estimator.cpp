#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "../support/analytic_plant.hpp"
#include "../support/sensor_run.hpp"
#include "../support/test_model.hpp"
#include "trep/controller/base_estimator.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/hw_bridge/state_estimator.hpp"
#include "trep/trajectory/trajectory.hpp"

using namespace trep;
using test_support::trep_model;

namespace {
// Exact signals: the fit's only errors are the central differences on F's output.
constexpr double kExactStiffnessTolerance = 1e-3;  // relative; measured 2e-5 (analytic plant), 4e-6 (Simbody)
constexpr double kExactDampingTolerance = 1e-3;    // relative; measured 1e-5 (analytic plant), 2e-4 (Simbody)
// The emulator's quantized, noisy sensors: the issue asks 5 % on K_b; measured at most 0.015 %.
constexpr double kNoisyStiffnessTolerance = 0.002;
// D_b's force is 4 % of K_b's at the base mode, so it is the harder one: measured at most 0.6 %.
constexpr double kNoisyDampingTolerance = 0.03;
constexpr double kMomentumTolerance = 1e-6;  // relative, central difference of M x_CoM against p

double stiffness() { return trep_model().params.base_stiffness_n_m; }
double damping() { return trep_model().params.base_damping_n_s_m; }

// The reference circle with PIVS on the analytic plant, the estimator fed every period.
controller::BaseEstimate run_circle(controller::BaseEstimator& estimator) {
  const model::TrepModel& m = trep_model();
  test_support::AnalyticPlant plant;
  plant.params = m.params;
  plant.state = m.initial_state;
  const trajectory::Plan plan =
      trajectory::circle_scenario(model::tip_position(m.params, 0, plant.state.q), m.circle, m.circle.radius_m);
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  for (int k = 0; k < 4000; ++k) {
    const trajectory::Reference r = trajectory::evaluate(plan, k * m.control_period_s);
    const model::Vec4 ddz = plant.acceleration(plant.state);
    estimator.update(m.params, plant.state, ddz.tail<3>(), ddz[0], static_cast<std::uint64_t>(k));
    controller::pivs_torque(m.params, m.gains, plant.state, ddz[0], r, cmd, diag);
    plant.step(cmd.tau, m.control_period_s);
  }
  return estimator.estimate(m.params);
}

const std::vector<test_support::SensorSample>& scenario(std::uint64_t seed) {
  static std::map<std::uint64_t, std::vector<test_support::SensorSample>> runs;
  auto it = runs.find(seed);
  if (it == runs.end()) {
    test_support::SensorRunOptions o;
    o.seed = seed;
    it = runs.emplace(seed, test_support::sensor_run(o)).first;
  }
  return it->second;
}

// What the controller gets from the bridge: the StateEstimator's output for each sensor packet.
controller::BaseEstimate run_on_bridge_states(const std::vector<test_support::SensorSample>& samples,
                                              const std::function<bool(std::size_t)>& lost = nullptr) {
  const model::TrepModel& m = trep_model();
  hw_bridge::StateEstimator bridge({}, m.control_period_s);
  controller::BaseEstimator estimator;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    if (lost && lost(k)) continue;
    const hw_bridge::EstimatedState& e = bridge.update(samples[k].measured);
    estimator.update(m.params, e.state, e.ddq_rad_s2, e.base_ddx_m_s2, e.seq);
  }
  return estimator.estimate(m.params);
}

void print(const char* what, const controller::BaseEstimate& e) {
  std::printf("%s: K_b %.2f N/m (%+.3f %%), D_b %.3f N s/m (%+.2f %%), %.4f Hz, damping ratio %.5f, %ld samples\n",
              what, e.stiffness_n_m, 100 * (e.stiffness_n_m / stiffness() - 1), e.damping_n_s_m,
              100 * (e.damping_n_s_m / damping() - 1), e.natural_frequency_hz, e.damping_ratio, e.samples);
}
}  // namespace

TEST(BaseEstimator, TheBaseRowIsTheMomentumBalance) {
  // p = H_b x_b' + H_bm q' is M x_CoM': the estimator's positions-only form rests on this.
  const model::ModelParams& p = trep_model().params;
  model::RobotState s = trep_model().initial_state;
  s.dq = {0.7, -1.1, 0.4};
  s.base_dx_m_s = 0.02;
  model::Dynamics d;
  model::compute_dynamics(p, s.q, s.dq, d);
  const double momentum = d.H_b * s.base_dx_m_s + d.H_bm.dot(s.dq.transpose());
  constexpr double h = 1e-6;
  const auto com = [&](double t) { return model::com_position(p, s.base_x_m + s.base_dx_m_s * t, s.q + s.dq * t)[0]; };
  EXPECT_NEAR(p.total_mass_kg() * (com(h) - com(-h)) / (2 * h), momentum, kMomentumTolerance * std::abs(momentum));
  EXPECT_DOUBLE_EQ(d.H_b, p.total_mass_kg());
}

TEST(BaseEstimator, RecoversTheBaseModeFromTheScenario) {
  const model::ModelParams& p = trep_model().params;
  controller::BaseEstimator estimator;
  const controller::BaseEstimate e = run_circle(estimator);
  print("analytic plant, torque pivs, exact", e);
  const double f_model = std::sqrt(p.base_stiffness_n_m / p.total_mass_kg()) / (2 * M_PI);
  const double zeta_model = p.base_damping_n_s_m / (2 * std::sqrt(p.base_stiffness_n_m * p.total_mass_kg()));
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.stiffness_n_m, stiffness(), kExactStiffnessTolerance * stiffness());
  EXPECT_NEAR(e.damping_n_s_m, damping(), kExactDampingTolerance * damping());
  EXPECT_NEAR(e.natural_frequency_hz, f_model, kExactStiffnessTolerance * f_model);
  EXPECT_NEAR(e.damping_ratio, zeta_model, kExactDampingTolerance * zeta_model);
  EXPECT_NEAR(f_model, 3.0, 0.01);  // model.md: 3.0 Hz with the arm locked
}

TEST(BaseEstimator, ExactOnTheVelocityServoedSimbodyPlant) {
  const model::TrepModel& m = trep_model();
  controller::BaseEstimator estimator;
  const auto& run = scenario(1);
  for (std::size_t k = 0; k < run.size(); ++k)
    estimator.update(m.params, run[k].truth, run[k].ddz.tail<3>(), run[k].ddz[0], k + 1);
  const controller::BaseEstimate e = estimator.estimate(m.params);
  print("Simbody, pivs_velocity, exact", e);
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.stiffness_n_m, stiffness(), kExactStiffnessTolerance * stiffness());
  EXPECT_NEAR(e.damping_n_s_m, damping(), kExactDampingTolerance * damping());
}

TEST(BaseEstimator, WithinFivePercentOnTheEmulatorsNoisySignals) {
  for (std::uint64_t seed : {1, 2, 3}) {
    const controller::BaseEstimate e = run_on_bridge_states(scenario(seed));
    print(("Simbody, pivs_velocity, emulator sensors + StateEstimator, seed " + std::to_string(seed)).c_str(), e);
    ASSERT_TRUE(e.valid);
    EXPECT_NEAR(e.stiffness_n_m, stiffness(), kNoisyStiffnessTolerance * stiffness()) << seed;
    EXPECT_NEAR(e.damping_n_s_m, damping(), kNoisyDampingTolerance * damping()) << seed;
  }
}

TEST(BaseEstimator, LostStatesAreFilledInAndLongGapsRestart) {
  const auto& run = scenario(1);
  std::mt19937_64 rng(11);
  std::bernoulli_distribution loss(0.02);
  std::vector<bool> lose(run.size());
  for (std::size_t k = 0; k < run.size(); ++k) lose[k] = loss(rng) || (k >= 1500 && k < 1600);  // and 100 in a row
  const controller::BaseEstimate clean = run_on_bridge_states(run);
  const controller::BaseEstimate lossy = run_on_bridge_states(run, [&](std::size_t k) { return lose[k]; });
  print("2 % of the states lost and a gap of 100", lossy);
  ASSERT_TRUE(lossy.valid);
  EXPECT_NEAR(lossy.stiffness_n_m, stiffness(), kNoisyStiffnessTolerance * stiffness());
  EXPECT_NEAR(lossy.damping_n_s_m, damping(), kNoisyDampingTolerance * damping());
  EXPECT_LT(lossy.samples, clean.samples);
}

TEST(BaseEstimator, NoMotionNoEstimateAndNonFiniteIgnored) {
  const model::TrepModel& m = trep_model();
  controller::BaseEstimator estimator;
  for (int k = 0; k < 1000; ++k) estimator.update(m.params, m.initial_state, model::Vec3::Zero(), 0.0);
  EXPECT_FALSE(estimator.estimate(m.params).valid);
  EXPECT_EQ(estimator.estimate(m.params).samples, 0);
  model::RobotState bad = m.initial_state;
  bad.base_x_m = std::nan("");
  estimator.update(m.params, bad, model::Vec3::Zero(), 0.0);
  EXPECT_EQ(estimator.estimate(m.params).samples, 0);
  EXPECT_THROW(controller::BaseEstimator(controller::BaseEstimatorOptions{0.0}), std::invalid_argument);
  EXPECT_THROW(controller::BaseEstimator(controller::BaseEstimatorOptions{1.0, 0.001, 100.0}), std::invalid_argument);
}
