#include <gtest/gtest.h>

#include "../support/test_model.hpp"

#include <cmath>

#include "../support/analytic_plant.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/trajectory/trajectory.hpp"

using namespace trep;
using controller::PivsGains;

namespace {

using test_support::trep_model;

struct ClosedLoopResult {
  double final_tip_error_m = 0;
  double max_late_tip_error_m = 0;  // over the last 0.5 s
  double energy_rate_1_s = 0;       // ln(E(0) / E_envelope(end)) / T
  bool any_guard = false;
};

// Runs the law against the analytic plant; x_b'' is measured at the start of each period.
ClosedLoopResult run_closed_loop(test_support::AnalyticPlant plant, const PivsGains& gains,
                                 const trajectory::Plan& plan, double duration_s) {
  const model::TrepModel& m = trep_model();
  const double dt = m.control_period_s;
  const int steps = static_cast<int>(std::lround(duration_s / dt));
  ClosedLoopResult r;
  const double e0 = test_support::base_energy(m.params, plant.state);
  double envelope = 0;
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const trajectory::Reference ref = trajectory::evaluate(plan, t);
    controller::pivs_torque(m.params, gains, plant.state, plant.base_acceleration(), ref, cmd, diag);
    r.any_guard = r.any_guard || diag.nonfinite_guard;
    if (t > duration_s - 0.5) r.max_late_tip_error_m = std::max(r.max_late_tip_error_m, diag.tip_error.norm());
    r.final_tip_error_m = diag.tip_error.norm();
    plant.step(cmd.tau, dt);
    // Envelope of the base energy over the last 0.3 s (spring and kinetic parts trade places).
    if (t > duration_s - 0.3) envelope = std::max(envelope, test_support::base_energy(m.params, plant.state));
  }
  r.energy_rate_1_s = std::log(e0 / envelope) / duration_s;
  return r;
}

test_support::AnalyticPlant plant_at_start(bool friction) {
  test_support::AnalyticPlant p;
  p.params = trep_model().params;
  p.joint_friction = friction;
  p.state = trep_model().initial_state;
  return p;
}

PivsGains pivs_gains(double b_b) { return {trep_model().gains.K_v, trep_model().gains.K_p, b_b}; }

// A reference at rest at x (explicit zeros: a braced {} Eigen member would be left uninitialized).
controller::TaskReference hold_at(const model::Vec2& x) { return {x, model::Vec2::Zero(), model::Vec2::Zero()}; }

}  // namespace

TEST(Pivs, TracksOnTheExactModelWithoutFriction) {
  // Start 2 mm off a 2 cm quintic line, then hold: the error must vanish (exact model, no
  // friction). Not the full circle: without friction nothing damps PIVS's self-motion there.
  test_support::AnalyticPlant plant = plant_at_start(false);
  const model::Vec2 tip0 = model::tip_position(plant.params, 0, plant.state.q);
  trajectory::Plan plan = trajectory::start_at("line", tip0 + model::Vec2(0.002, 0.0));
  trajectory::append_line(plan, tip0 + model::Vec2(0.002, 0.02), 1.0);
  trajectory::append_hold(plan, 1.5);
  const ClosedLoopResult r = run_closed_loop(plant, pivs_gains(trep_model().gains.b_b), plan, 2.5);
  constexpr double kFinalErrorTolerance_m = 1e-6;
  EXPECT_LT(r.final_tip_error_m, kFinalErrorTolerance_m);
  EXPECT_FALSE(r.any_guard);
}

TEST(Pivs, VibrationTermDampsTheBaseThreeTimesFaster) {
  // Hold-only test of model.md: x_b(0) = 5 mm, tip held where it is at q0 with x_b = 0.
  test_support::AnalyticPlant plant = plant_at_start(true);
  const model::Vec2 hold_point = model::tip_position(plant.params, 0, plant.state.q);
  plant.state.base_x_m = 0.005;
  trajectory::Plan plan = trajectory::start_at("hold", hold_point);
  trajectory::append_hold(plan, 2.0);
  const ClosedLoopResult with_pivs = run_closed_loop(plant, pivs_gains(trep_model().gains.b_b), plan, 2.0);
  const ClosedLoopResult without = run_closed_loop(plant, pivs_gains(0.0), plan, 2.0);
  constexpr double kRequiredSpeedup = 3.0;
  EXPECT_GT(with_pivs.energy_rate_1_s, kRequiredSpeedup * without.energy_rate_1_s)
      << "pivs " << with_pivs.energy_rate_1_s << " 1/s, b_b = 0 " << without.energy_rate_1_s << " 1/s";
  EXPECT_GT(without.energy_rate_1_s, 0.0);
}

TEST(Pivs, SignConventionGivesPositiveAddedDamping) {
  const model::TrepModel& m = trep_model();
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  const model::Vec2 tip = model::tip_position(m.params, 0, m.initial_state.q);
  controller::pivs_torque(m.params, pivs_gains(m.gains.b_b), m.initial_state, 0.0, hold_at(tip), cmd, diag);
  EXPECT_GT(diag.added_damping_kg_s, 0.0);
  EXPECT_FALSE(diag.damping_nonpositive);
  EXPECT_NEAR(diag.det_jvs, -diag.added_damping_kg_s / m.gains.b_b, 1e-15);
}

TEST(Pivs, ZeroBbIsPlainPseudoinverse) {
  // With b_b = 0 the joint acceleration has no null-space part: n_bd . q''_ref = 0 for a
  // reference that needs no self-motion.
  const model::TrepModel& m = trep_model();
  model::RobotState s = m.initial_state;
  s.base_dx_m_s = 0.01;
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  const model::Vec2 tip = model::tip_position(m.params, 0, s.q);
  controller::pivs_torque(m.params, pivs_gains(0.0), s, 0.0, hold_at(tip + model::Vec2(0.001, 0)), cmd, diag);
  EXPECT_NEAR(cmd.qdd_ref.dot(diag.null_space_dir), 0.0, 1e-9);
  controller::pivs_torque(m.params, pivs_gains(m.gains.b_b), s, 0.0, hold_at(tip + model::Vec2(0.001, 0)), cmd, diag);
  EXPECT_GT(std::abs(cmd.qdd_ref.dot(diag.null_space_dir)), 1e-6);
}

TEST(Pivs, NonFiniteInputGivesSafeLimitedCommandAndFlag) {
  const model::TrepModel& m = trep_model();
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  model::RobotState s = m.initial_state;
  s.q[1] = std::nan("");
  controller::pivs_torque(m.params, pivs_gains(m.gains.b_b), s, 0.0, {}, cmd, diag);
  EXPECT_TRUE(diag.nonfinite_guard);
  EXPECT_TRUE(cmd.tau.allFinite());
  EXPECT_TRUE((cmd.tau.cwiseAbs().array() <= m.params.limits.tau_nm.array()).all());
}

TEST(Pivs, TorqueSaturatesAtModelLimits) {
  const model::TrepModel& m = trep_model();
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  const model::Vec2 tip = model::tip_position(m.params, 0, m.initial_state.q);
  // A 10 cm step asks for far more than the limits allow.
  controller::pivs_torque(m.params, pivs_gains(m.gains.b_b), m.initial_state, 0.0, hold_at(tip + model::Vec2(0.1, 0)),
                          cmd, diag);
  EXPECT_TRUE(diag.torque_saturated);
  EXPECT_TRUE((cmd.tau.cwiseAbs().array() <= m.params.limits.tau_nm.array()).all());
}

TEST(Laws, UnknownLawNamesTheKnownOnes) {
  EXPECT_EQ(controller::parse_law("pivs"), controller::Law::Pivs);
  EXPECT_EQ(controller::parse_law("pinv"), controller::Law::Pinv);
  try {
    controller::parse_law("foo");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'foo'"), std::string::npos);
  }
}
