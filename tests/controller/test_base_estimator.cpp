#include <gtest/gtest.h>

#include "../support/analytic_plant.hpp"
#include "../support/test_model.hpp"
#include "trep/controller/base_estimator.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/trajectory/trajectory.hpp"

using namespace trep;
using test_support::trep_model;

namespace {
constexpr double kFrequencyTolerance = 0.01;  // relative
constexpr double kDampingTolerance = 0.05;    // relative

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
    estimator.update(m.params, plant.state, ddz.tail<3>(), ddz[0]);
    controller::pivs_torque(m.params, m.gains, plant.state, ddz[0], r, cmd, diag);
    plant.step(cmd.tau, m.control_period_s);
  }
  return estimator.estimate(m.params);
}
}  // namespace

TEST(BaseEstimator, RecoversTheBaseModeFromTheScenario) {
  const model::ModelParams& p = trep_model().params;
  controller::BaseEstimator estimator;
  const controller::BaseEstimate e = run_circle(estimator);
  const double f_model = std::sqrt(p.base_stiffness_n_m / p.total_mass_kg()) / (2 * M_PI);
  const double zeta_model = p.base_damping_n_s_m / (2 * std::sqrt(p.base_stiffness_n_m * p.total_mass_kg()));
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.natural_frequency_hz, f_model, kFrequencyTolerance * f_model);
  EXPECT_NEAR(e.damping_ratio, zeta_model, kDampingTolerance * zeta_model);
  EXPECT_NEAR(f_model, 3.0, 0.01);  // model.md: 3.0 Hz with the arm locked
}

TEST(BaseEstimator, NoMotionNoEstimateAndNonFiniteIgnored) {
  const model::TrepModel& m = trep_model();
  controller::BaseEstimator estimator;
  for (int k = 0; k < 1000; ++k) estimator.update(m.params, m.initial_state, model::Vec3::Zero(), 0.0);
  EXPECT_FALSE(estimator.estimate(m.params).valid);
  model::RobotState bad = m.initial_state;
  bad.base_x_m = std::nan("");
  estimator.update(m.params, bad, model::Vec3::Zero(), 0.0);
  EXPECT_EQ(estimator.estimate(m.params).samples, 0);
}
