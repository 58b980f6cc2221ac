// The law family of issue 4 (laws.hpp) against the analytic plant: tracking on the exact model,
// base damping, pivs_sr == pivs, the SCVS constraint, and the guards of every law.
#include <gtest/gtest.h>

#include "../support/test_model.hpp"

#include "trep/components/temp_dir.hpp"

#include <Eigen/LU>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <random>
#include <string>
#include <vector>

#include "../support/analytic_plant.hpp"
#include "trep/components/config.hpp"
#include "trep/controller/laws.hpp"
#include "trep/trajectory/trajectory.hpp"

using namespace trep;
using controller::CommandMode;
using controller::DlsUse;
using controller::Law;
using controller::LawOutput;
using controller::LawParams;
using model::Vec2;
using model::Vec3;

namespace {

using test_support::trep_model;
const model::ModelParams& params() { return trep_model().params; }

const Law kAllLaws[] = {Law::Pivs, Law::Pinv, Law::PivsVelocity, Law::PinvVelocity, Law::Scvs, Law::PivsSr};

constexpr double kEqualityTolerance = 1e-9;    // pivs_sr vs pivs [rad/s^2, N m]
constexpr double kConstraintTolerance = 1e-9;  // SCVS constraint [kg m/s^2] and task [m/s^2]
constexpr double kNullSpaceTolerance = 1e-9;   // J times a null-space term [m/s^2]
constexpr double kFarFromSingular_m = 0.06;    // sigma_min(J) of the random "far" states (q0: 0.068)
constexpr int kRandomTrials = 200;

// pivs_sr as the model file has it, with the true friction as its (identified) model.
LawParams model_params_with_friction() {
  LawParams p = controller::law_params(trep_model());
  p.friction.valid = true;
  p.friction.viscous_n_m_s_rad = params().joint_friction_n_m_s;
  return p;
}

test_support::AnalyticPlant plant_at_start(bool friction) {
  test_support::AnalyticPlant p;
  p.params = params();
  p.joint_friction = friction;
  p.state = trep_model().initial_state;
  p.set_velocity_servo(trep_model().velocity_servo);
  return p;
}

bool within_limits(const LawOutput& out) {
  const model::Limits& l = params().limits;
  return out.tau.allFinite() && out.dq_ref.allFinite() && out.qdd_ref.allFinite() &&
         (out.tau.cwiseAbs().array() <= l.tau_nm.array()).all() &&
         (out.dq_ref.cwiseAbs().array() <= l.dq_rad_s.array() * (1 + 1e-12)).all();
}

struct ClosedLoopResult {
  double final_tip_error_m = 0;
  double energy_rate_1_s = 0;  // ln(E(0) / E_envelope(end)) / T
  bool any_guard = false;
  bool all_finite_and_limited = true;
  bool any_saturation = false;
};

// Runs `law` through compute_command against the analytic plant (velocity laws on its joint rate
// servo); x_b'' is measured at the start of each period.
ClosedLoopResult run_closed_loop(Law law, const LawParams& gains, test_support::AnalyticPlant plant,
                                 const trajectory::Plan& plan, double duration_s) {
  const double dt = trep_model().control_period_s;
  const int steps = static_cast<int>(std::lround(duration_s / dt));
  ClosedLoopResult r;
  const double e0 = test_support::base_energy(params(), plant.state);
  double envelope = 0;
  LawOutput out;
  for (int k = 0; k < steps; ++k) {
    const double t = k * dt;
    const trajectory::Reference ref = trajectory::evaluate(plan, t);
    controller::compute_command(law, params(), gains, plant.state, plant.base_acceleration(), ref, out);
    r.any_guard = r.any_guard || out.diag.nonfinite_guard;
    r.any_saturation = r.any_saturation || out.diag.torque_saturated || out.diag.rate_saturated;
    r.all_finite_and_limited = r.all_finite_and_limited && within_limits(out);
    r.final_tip_error_m = out.diag.tip_error.norm();
    if (out.mode == CommandMode::Velocity)
      plant.step_velocity(out.dq_ref, dt);
    else
      plant.step(out.tau, dt);
    // Envelope of the base energy over the last 0.3 s (spring and kinetic parts trade places).
    if (t > duration_s - 0.3) envelope = std::max(envelope, test_support::base_energy(params(), plant.state));
  }
  r.all_finite_and_limited = r.all_finite_and_limited && plant.state.q.allFinite() && plant.state.dq.allFinite() &&
                             std::isfinite(plant.state.base_x_m);
  r.energy_rate_1_s = std::log(e0 / envelope) / duration_s;
  return r;
}

// Random states around the scenario's postures, far from the kinematic singularity.
model::RobotState random_far_state(std::mt19937& rng) {
  std::uniform_real_distribution<double> dq(-1.0, 1.0), dx(-0.005, 0.005), angle(-0.5, 0.5);
  for (;;) {
    model::RobotState s;
    s.q = trep_model().initial_state.q + Vec3(angle(rng), angle(rng), angle(rng));
    s.dq = {dq(rng), dq(rng), dq(rng)};
    s.base_x_m = dx(rng);
    s.base_dx_m_s = 10 * dx(rng);
    const model::Mat23 J = model::tip_jacobian(params(), s.q);
    const Eigen::Matrix2d JJt = J * J.transpose();
    const double sigma_min2 =
        JJt.determinant() / (0.5 * JJt.trace() + std::sqrt(0.25 * JJt.trace() * JJt.trace() - JJt.determinant()));
    if (std::sqrt(sigma_min2) > kFarFromSingular_m) return s;
  }
}

controller::TaskReference random_reference(std::mt19937& rng, const model::RobotState& s) {
  std::uniform_real_distribution<double> dx(-0.003, 0.003), dv(-0.1, 0.1), da(-1.0, 1.0);
  const Vec2 tip = model::tip_position(params(), s.base_x_m, s.q);
  return {tip + Vec2(dx(rng), dx(rng)), Vec2(dv(rng), dv(rng)), Vec2(da(rng), da(rng))};
}

// 2 mm off a 2 cm quintic line, then hold (as test_pivs): the error must vanish on the exact model.
trajectory::Plan line_plan() {
  const Vec2 tip0 = model::tip_position(params(), 0, trep_model().initial_state.q);
  trajectory::Plan plan = trajectory::start_at("line", tip0 + Vec2(0.002, 0.0));
  trajectory::append_line(plan, tip0 + Vec2(0.002, 0.02), 1.0);
  trajectory::append_hold(plan, 1.5);
  return plan;
}

// model.md's hold-only test: x_b(0) = 5 mm, tip held where it is at q0 with x_b = 0.
trajectory::Plan hold_plan() {
  trajectory::Plan plan = trajectory::start_at("hold", model::tip_position(params(), 0, trep_model().initial_state.q));
  trajectory::append_hold(plan, 2.0);
  return plan;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Names, modes, parameters

TEST(LawNames, ParseRoundTripsAndTheErrorListsEveryLaw) {
  for (Law law : kAllLaws) EXPECT_EQ(controller::parse_law(controller::law_name(law)), law);
  try {
    controller::parse_law("scvz");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "unknown control law 'scvz' (known: pivs, pinv, pivs_velocity, pinv_velocity, scvs, pivs_sr)");
  }
  EXPECT_EQ(controller::law_mode(Law::PivsVelocity), CommandMode::Velocity);
  EXPECT_EQ(controller::law_mode(Law::PinvVelocity), CommandMode::Velocity);
  for (Law law : {Law::Pivs, Law::Pinv, Law::Scvs, Law::PivsSr})
    EXPECT_EQ(controller::law_mode(law), CommandMode::Torque);
  const LawParams p = controller::law_params(trep_model());
  EXPECT_EQ(controller::law_b_b(Law::Pinv, p), 0.0);
  EXPECT_EQ(controller::law_b_b(Law::PinvVelocity, p), 0.0);
  EXPECT_EQ(controller::law_b_b(Law::PivsVelocity, p), trep_model().velocity_gains.b_b);
  EXPECT_EQ(controller::law_b_b(Law::PivsSr, p), trep_model().gains.b_b);
}

TEST(LawParamsFromModel, CarriesTheModelFileGainsAndNoFrictionModel) {
  const LawParams p = controller::law_params(trep_model());
  EXPECT_EQ(p.pivs.K_v, 200.0);
  EXPECT_EQ(p.pivs.K_p, 2500.0);
  EXPECT_EQ(p.pivs.b_b, 20000.0);
  EXPECT_EQ(p.velocity.K_p, 50.0);
  EXPECT_EQ(p.velocity.b_b, 20000.0);
  EXPECT_GT(p.scvs.G_b_kg_s, 0.0);
  EXPECT_GT(p.scvs.det_switch_kg_m3, 0.0);
  EXPECT_GT(p.pivs_sr.gains.k_n_1_s, 0.0);
  EXPECT_FALSE(p.friction.valid);  // identified later, never the plant's own value
  EXPECT_TRUE(trep_model().velocity_servo.configured());
}

TEST(LawParamsFromModel, BadNewKeysNameTheKey) {
  std::stringstream original;
  original << std::ifstream(TREP_MODEL_FILE).rdbuf();
  const trep::TempDir dir("test_laws");
  auto expect_error = [&](const std::string& from, const std::string& to, const std::string& needle) {
    std::string text = original.str();
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const std::string path = dir.file("model.yaml");
    std::ofstream(path) << text;
    try {
      model::load_model(path);
      ADD_FAILURE() << "no error for " << to;
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("  K_p: 50.0", "  K_p: .nan", "controller_velocity.K_p: expected a finite number");
  // The servo is continuous: its former sample rate is no longer a key.
  expect_error("  kp_n_m_s_rad:", "  rate_hz: 10000.0\n  kp_n_m_s_rad:", "velocity_servo.rate_hz: unknown key");
  expect_error("ki_n_m_rad: [840.0, 170.0, 110.0]", "ki_n_m_rad: [840.0, -1.0, 110.0]",
               "velocity_servo.ki_n_m_rad[1]: must be in [0, 1000000], got -1");
  expect_error("kp_n_m_s_rad: [84.0, 17.0, 11.0]", "kp_n_m_s_rad: [84.0, 0.0, 11.0]",
               "velocity_servo.kp_n_m_s_rad[1]: must be in [0.001, 10000], got 0");
  expect_error("  k_n_1_s:", "  k_n:", "controller_pivs_sr.k_n: unknown key");
  expect_error("  G_b_kg_s: 100.0", "  G_b_kg_s: -1.0", "controller_scvs.G_b_kg_s");
  expect_error("velocity_servo:", "velocity_servos:", "velocity_servos: unknown key");
}

TEST(Dispatch, PivsAndPinvAreTheTorqueLawOfThePaper) {
  std::mt19937 rng(21);
  const LawParams p = controller::law_params(trep_model());
  for (int trial = 0; trial < 20; ++trial) {
    const model::RobotState s = random_far_state(rng);
    const controller::TaskReference ref = random_reference(rng, s);
    controller::TorqueCommand direct;
    controller::LawDiagnostics diag;
    LawOutput out;
    controller::pivs_torque(params(), p.pivs, s, 0.3, ref, direct, diag);
    controller::compute_command(Law::Pivs, params(), p, s, 0.3, ref, out);
    EXPECT_EQ(out.mode, CommandMode::Torque);
    EXPECT_EQ(out.tau, direct.tau);
    EXPECT_EQ(out.dq_ref, Vec3::Zero());
    controller::PivsGains pinv = p.pivs;
    pinv.b_b = 0;
    controller::pivs_torque(params(), pinv, s, 0.3, ref, direct, diag);
    controller::compute_command(Law::Pinv, params(), p, s, 0.3, ref, out);
    EXPECT_EQ(out.tau, direct.tau);
    EXPECT_EQ(out.diag.added_damping_kg_s, 0.0);
  }
}

// ---------------------------------------------------------------------------------------------
// Tracking on the exact model (analytic plant without friction)

TEST(Tracking, EveryLawButScvsConvergesOnTheExactModel) {
  LawParams gains = controller::law_params(trep_model());
  gains.friction.valid = true;  // the exact model has no friction: the exact friction model is zero
  constexpr double kFinalError_m = 1e-6;
  // pinv leaves the undamped base ringing (no friction here either) and the inertial tip with it.
  constexpr double kPinvFinalError_m = 3e-5;
  for (Law law : {Law::Pivs, Law::Pinv, Law::PivsSr, Law::PivsVelocity}) {
    const ClosedLoopResult r = run_closed_loop(law, gains, plant_at_start(false), line_plan(), 2.5);
    EXPECT_LT(r.final_tip_error_m, law == Law::Pinv ? kPinvFinalError_m : kFinalError_m) << controller::law_name(law);
    EXPECT_FALSE(r.any_guard) << controller::law_name(law);
    EXPECT_TRUE(r.all_finite_and_limited) << controller::law_name(law);
  }
}

TEST(Tracking, ScvsConvergesOnTheExactModelAwayFromItsSingularity) {
  // The line stays clear of det J_vs = 0; SCVS's joint motion is fully determined (no self-motion).
  const LawParams gains = controller::law_params(trep_model());
  const ClosedLoopResult r = run_closed_loop(Law::Scvs, gains, plant_at_start(false), line_plan(), 2.5);
  constexpr double kFinalError_m = 1e-6;
  EXPECT_LT(r.final_tip_error_m, kFinalError_m);
  EXPECT_FALSE(r.any_guard);
  EXPECT_TRUE(r.all_finite_and_limited);
}

// ---------------------------------------------------------------------------------------------
// Vibration suppression: hold-only test from 5 mm (with the plant's joint friction)

TEST(VibrationTerm, BaseEnergyDecaysThreeTimesFasterThanWithoutIt) {
  // Compared with b_b = 0, but never with less than the base's own damper D_b / H_b: with b_b = 0
  // the velocity law's inertial tip feedback through the servo lag pumps the base (energy grows,
  // -0.7 1/s), which would make "3x faster" empty.
  constexpr double kRequiredSpeedup = 3.0;
  const double passive_rate_1_s = params().base_damping_n_s_m / params().total_mass_kg();
  test_support::AnalyticPlant plant = plant_at_start(true);
  plant.state.base_x_m = 0.005;
  for (Law law : {Law::Pivs, Law::PivsVelocity, Law::PivsSr}) {
    const LawParams with = model_params_with_friction();
    LawParams without = with;
    without.pivs.b_b = 0;
    without.velocity.b_b = 0;
    const ClosedLoopResult r_with = run_closed_loop(law, with, plant, hold_plan(), 2.0);
    const ClosedLoopResult r_without = run_closed_loop(law, without, plant, hold_plan(), 2.0);
    EXPECT_GT(r_with.energy_rate_1_s, kRequiredSpeedup * std::max(r_without.energy_rate_1_s, passive_rate_1_s))
        << controller::law_name(law) << ": " << r_with.energy_rate_1_s << " 1/s, b_b = 0 " << r_without.energy_rate_1_s
        << " 1/s";
    EXPECT_FALSE(r_with.any_guard) << controller::law_name(law);
  }
}

// ---------------------------------------------------------------------------------------------
// pivs_sr

TEST(PivsSr, EqualsPivsFarFromTheSingularityWithItsExtraTermsOff) {
  std::mt19937 rng(4242);
  const LawParams base = controller::law_params(trep_model());
  // Three ways to switch the extras off: nothing; a zero friction model; DLS on without a friction
  // model (far from the singularity its damping is zero).
  std::vector<controller::PivsSrParams> variants(3, base.pivs_sr);
  std::vector<controller::FrictionModel> frictions(3);
  for (auto& v : variants) v.gains.k_n_1_s = 0;
  variants[0].dls = DlsUse::Never;
  variants[1].dls = DlsUse::Never;
  frictions[1].valid = true;
  variants[2].dls = DlsUse::WithoutFrictionModel;
  ASSERT_LT(base.pivs_sr.gains.dls_sigma_threshold_m, kFarFromSingular_m);
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const model::RobotState s = random_far_state(rng);
    const controller::TaskReference ref = random_reference(rng, s);
    const double base_ddx = std::uniform_real_distribution<double>(-1, 1)(rng);
    controller::TorqueCommand pivs, sr;
    controller::LawDiagnostics pivs_diag, sr_diag;
    controller::pivs_torque(params(), base.pivs, s, base_ddx, ref, pivs, pivs_diag);
    for (std::size_t v = 0; v < variants.size(); ++v) {
      controller::pivs_sr_torque(params(), base.pivs, variants[v], frictions[v], s, base_ddx, ref, sr, sr_diag);
      EXPECT_LT((sr.qdd_ref - pivs.qdd_ref).cwiseAbs().maxCoeff(), kEqualityTolerance)
          << "trial " << trial << " variant " << v;
      EXPECT_LT((sr.tau - pivs.tau).cwiseAbs().maxCoeff(), kEqualityTolerance) << "trial " << trial << " variant " << v;
      EXPECT_EQ(sr_diag.dls_damping_m, 0.0);
    }
  }
}

TEST(PinvVelocity, IsTheVelocityLawWithoutItsVibrationTerm) {
  std::mt19937 rng(515);
  LawParams p = controller::law_params(trep_model());
  ASSERT_NE(p.velocity.b_b, 0.0);
  LawParams zero = p;
  zero.velocity.b_b = 0;
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const model::RobotState s = random_far_state(rng);
    const controller::TaskReference ref = random_reference(rng, s);
    LawOutput pinv, expected, pivs;
    controller::compute_command(Law::PinvVelocity, params(), p, s, 0.0, ref, pinv);
    controller::compute_command(Law::PivsVelocity, params(), zero, s, 0.0, ref, expected);
    controller::compute_command(Law::PivsVelocity, params(), p, s, 0.0, ref, pivs);
    EXPECT_EQ(pinv.mode, CommandMode::Velocity);
    EXPECT_EQ(pinv.dq_ref, expected.dq_ref) << "trial " << trial;
    if (s.base_x_m != 0) {
      EXPECT_NE(pinv.dq_ref, pivs.dq_ref) << "trial " << trial;
    }
  }
}

TEST(PivsSr, NullSpaceDampingAndVibrationTermStayInTheNullSpaceOfJ) {
  std::mt19937 rng(77);
  LawParams p = model_params_with_friction();
  p.pivs_sr.dls = DlsUse::Never;
  for (bool toward_vibration_rate : {false, true}) {
    p.pivs_sr.gains.damp_toward_vibration_rate = toward_vibration_rate;
    for (int trial = 0; trial < kRandomTrials; ++trial) {
      const model::RobotState s = random_far_state(rng);
      const controller::TaskReference ref = random_reference(rng, s);
      controller::TorqueCommand pivs, sr;
      controller::LawDiagnostics pivs_diag, diag;
      controller::pivs_torque(params(), p.pivs, s, 0.0, ref, pivs, pivs_diag);
      controller::pivs_sr_torque(params(), p.pivs, p.pivs_sr, p.friction, s, 0.0, ref, sr, diag);
      const model::Mat23 J = model::tip_jacobian(params(), s.q);
      // Same task acceleration J q'' as PIVS: the added joint acceleration lies in the null space.
      EXPECT_LT((J * (sr.qdd_ref - pivs.qdd_ref)).norm(), kNullSpaceTolerance) << "trial " << trial;
      EXPECT_GT((sr.qdd_ref - pivs.qdd_ref).norm(), 0.0);
      if (!diag.torque_saturated && !pivs_diag.torque_saturated) {
        model::Dynamics d;
        model::compute_dynamics(params(), s.q, s.dq, d);
        const Vec3 expected =
            pivs.tau + d.H_m * (sr.qdd_ref - pivs.qdd_ref) + p.friction.viscous_n_m_s_rad.cwiseProduct(s.dq);
        EXPECT_LT((sr.tau - expected).cwiseAbs().maxCoeff(), kEqualityTolerance) << "trial " << trial;
      }
    }
  }
}

TEST(PivsSr, DampedLeastSquaresActsOnTheFeedbackOnly) {
  // Near the singular pass (sigma_min below the threshold) with zero tracking error the feedback
  // vanishes, so DLS changes nothing; with an error it damps the feedback.
  const LawParams p = controller::law_params(trep_model());  // no friction model: DLS fallback
  ASSERT_EQ(p.pivs_sr.dls, DlsUse::WithoutFrictionModel);
  model::RobotState s;
  s.q = Vec3(90, 0, 10) * (M_PI / 180);  // arm nearly straight
  s.dq = Vec3(0.3, -0.2, 0.1);
  model::TipKinematics kin;
  model::compute_tip_kinematics(params(), s, kin);
  controller::PivsSrParams no_k_n = p.pivs_sr;
  no_k_n.gains.k_n_1_s = 0;
  controller::TorqueCommand pivs, sr;
  controller::LawDiagnostics pivs_diag, sr_diag;
  const controller::TaskReference exact{kin.p_WE, model::tip_velocity(kin, s), Vec2(0.2, -0.1)};
  controller::pivs_torque(params(), p.pivs, s, 0.0, exact, pivs, pivs_diag);
  controller::pivs_sr_torque(params(), p.pivs, no_k_n, p.friction, s, 0.0, exact, sr, sr_diag);
  ASSERT_LT(sr_diag.sigma_min_m, p.pivs_sr.gains.dls_sigma_threshold_m);
  ASSERT_FALSE(sr_diag.singular_guard);
  EXPECT_GT(sr_diag.dls_damping_m, 0.0);
  EXPECT_LT((sr.qdd_ref - pivs.qdd_ref).cwiseAbs().maxCoeff(), kEqualityTolerance);
  const Vec3 feedforward_qdd = pivs.qdd_ref;
  const controller::TaskReference off{kin.p_WE + Vec2(0.001, 0.001), exact.v_d, exact.a_d};
  controller::pivs_torque(params(), p.pivs, s, 0.0, off, pivs, pivs_diag);
  controller::pivs_sr_torque(params(), p.pivs, no_k_n, p.friction, s, 0.0, off, sr, sr_diag);
  EXPECT_LT((sr.qdd_ref - feedforward_qdd).norm(), (pivs.qdd_ref - feedforward_qdd).norm());
}

// ---------------------------------------------------------------------------------------------
// SCVS

TEST(Scvs, SatisfiesItsConstraintAndTheTaskAwayFromItsSingularity) {
  std::mt19937 rng(99);
  const LawParams p = controller::law_params(trep_model());
  int tested = 0;
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const model::RobotState s = random_far_state(rng);
    const controller::TaskReference ref = random_reference(rng, s);
    controller::TorqueCommand cmd;
    controller::LawDiagnostics diag;
    controller::scvs_torque(params(), p.pivs, p.scvs, s, 0.0, ref, cmd, diag);
    if (diag.scvs_switched) continue;  // near det J_vs = 0: the constants apply, not the constraint
    ++tested;
    model::Dynamics d;
    model::compute_dynamics(params(), s.q, s.dq, d);
    model::TipKinematics kin;
    model::compute_tip_kinematics(params(), s, kin);
    // Constraint (3): H_bm q'' = G_b x_b'.
    EXPECT_NEAR(d.H_bm.dot(cmd.qdd_ref.transpose()), p.scvs.G_b_kg_s * s.base_dx_m_s, kConstraintTolerance)
        << "trial " << trial;
    // Task: J q'' = v'_ref - J' q' with v'_ref of (21).
    const Vec2 v = model::tip_velocity(kin, s);
    const Vec2 a_ref = ref.a_d + p.pivs.K_v * (ref.v_d - v) + p.pivs.K_p * (ref.x_d - kin.p_WE);
    EXPECT_LT((kin.J * cmd.qdd_ref - (a_ref - kin.Jdot_dq)).norm(), kConstraintTolerance) << "trial " << trial;
    EXPECT_NEAR(diag.added_damping_kg_s, p.scvs.G_b_kg_s, 1e-9);
    EXPECT_NEAR(diag.reactionless_kg_m_s, std::abs(d.H_bm.dot(s.dq.transpose())), 1e-15);
  }
  EXPECT_GT(tested, kRandomTrials / 2);
}

TEST(Scvs, SwitchesToConstantsNearItsSingularity) {
  // A posture with det J_vs = 0 near q0: bisect between q0 (det J_vs' > 0) and a seeded random
  // posture where it is < 0.
  const LawParams p = controller::law_params(trep_model());
  auto D_at = [&](const Vec3& q) {
    model::Dynamics d;
    model::compute_dynamics(params(), q, Vec3::Zero(), d);
    return -model::det_jvs(model::tip_jacobian(params(), q), d.H_bm);
  };
  const Vec3 q0 = trep_model().initial_state.q;
  ASSERT_GT(D_at(q0), 0.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  Vec3 q_neg = q0;
  for (int i = 0; i < 1000 && D_at(q_neg) >= 0; ++i) q_neg = q0 + Vec3(angle(rng), angle(rng), angle(rng));
  ASSERT_LT(D_at(q_neg), 0.0) << "no algorithmic singularity near q0";
  double lo = 0, hi = 1;
  for (int i = 0; i < 60; ++i) (D_at(q0 + 0.5 * (lo + hi) * (q_neg - q0)) > 0 ? lo : hi) = 0.5 * (lo + hi);
  model::RobotState s = trep_model().initial_state;
  s.q = q0 + lo * (q_neg - q0);  // det J_vs' = 0 to rounding
  s.base_dx_m_s = 0.02;
  const Vec2 tip = model::tip_position(params(), 0, s.q);
  controller::TorqueCommand cmd;
  controller::LawDiagnostics diag;
  controller::scvs_torque(params(), p.pivs, p.scvs, s, 0.0, {tip + Vec2(0.001, 0), Vec2::Zero(), Vec2::Zero()}, cmd,
                          diag);
  EXPECT_TRUE(diag.scvs_switched);
  EXPECT_FALSE(diag.nonfinite_guard);
  EXPECT_TRUE(cmd.tau.allFinite());
  EXPECT_TRUE(cmd.qdd_ref.allFinite());
  EXPECT_LT(std::abs(diag.det_jvs), p.scvs.det_switch_kg_m3);
}

// ---------------------------------------------------------------------------------------------
// Guards

TEST(Guards, NonFiniteInputsGiveTheSafeCommandAndAFlag) {
  const LawParams p = model_params_with_friction();
  const model::RobotState s0 = trep_model().initial_state;
  const Vec2 tip = model::tip_position(params(), 0, s0.q);
  const controller::TaskReference ref0{tip, Vec2::Zero(), Vec2::Zero()};
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  // Every scalar input: 8 state fields, 6 reference fields, x_b''.
  constexpr int kFields = 15;
  for (Law law : kAllLaws) {
    for (int field = 0; field < kFields; ++field) {
      for (double bad : bad_values) {
        model::RobotState s = s0;
        s.dq = Vec3(0.4, -0.3, 0.2);
        controller::TaskReference ref = ref0;
        double base_ddx = 0.1;
        if (field == 0)
          s.base_x_m = bad;
        else if (field == 1)
          s.base_dx_m_s = bad;
        else if (field < 5)
          s.q[field - 2] = bad;
        else if (field < 8)
          s.dq[field - 5] = bad;
        else if (field < 10)
          ref.x_d[field - 8] = bad;
        else if (field < 12)
          ref.v_d[field - 10] = bad;
        else if (field < 14)
          ref.a_d[field - 12] = bad;
        else
          base_ddx = bad;
        LawOutput out;
        controller::compute_command(law, params(), p, s, base_ddx, ref, out);
        const std::string what =
            std::string(controller::law_name(law)) + " field " + std::to_string(field) + " = " + std::to_string(bad);
        EXPECT_TRUE(out.diag.nonfinite_guard) << what;
        EXPECT_TRUE(within_limits(out)) << what;
        if (out.mode == CommandMode::Velocity)
          EXPECT_EQ(out.dq_ref, Vec3::Zero()) << what;
        else
          EXPECT_EQ(out.tau, model::safe_stop_torque(params(), s.dq)) << what;
      }
    }
  }
}

TEST(Guards, ReferenceFarOutsideTheWorkspaceGivesALimitedCommandAndAFlag) {
  const LawParams p = model_params_with_friction();
  const model::RobotState s = trep_model().initial_state;
  const controller::TaskReference far{Vec2(2.0, 2.0), Vec2(1.0, -1.0), Vec2::Zero()};
  for (Law law : kAllLaws) {
    LawOutput out;
    controller::compute_command(law, params(), p, s, 0.0, far, out);
    EXPECT_TRUE(within_limits(out)) << controller::law_name(law);
    EXPECT_TRUE(out.diag.torque_saturated || out.diag.rate_saturated) << controller::law_name(law);
    EXPECT_FALSE(out.diag.nonfinite_guard) << controller::law_name(law);
  }
}

TEST(Guards, ExactSingularConfigurationGivesALimitedCommandAndAFlag) {
  // q = 0: arm straight along +X, J's X row is exactly zero, det(J J^T) = 0.
  const LawParams p = model_params_with_friction();
  model::RobotState s;
  s.dq = Vec3(0.1, -0.1, 0.05);
  s.base_dx_m_s = 0.01;
  const Vec2 tip = model::tip_position(params(), 0, s.q);
  for (const Vec2& x_d : {Vec2(tip + Vec2(-0.01, 0.005)), Vec2(2.0, 2.0)}) {
    for (Law law : kAllLaws) {
      LawOutput out;
      controller::compute_command(law, params(), p, s, 0.0, {x_d, Vec2::Zero(), Vec2::Zero()}, out);
      EXPECT_EQ(out.diag.det_jjt, 0.0);
      EXPECT_TRUE(out.diag.singular_guard) << controller::law_name(law);
      EXPECT_TRUE(within_limits(out)) << controller::law_name(law);
      EXPECT_FALSE(out.diag.nonfinite_guard) << controller::law_name(law);
    }
  }
}

TEST(Guards, ClosedLoopTowardAFarReferenceStaysFiniteAndLimited) {
  // The arm stretches toward the workspace boundary (through the singularity) and stays there.
  const LawParams p = model_params_with_friction();
  trajectory::Plan plan = trajectory::start_at("far", Vec2(1.0, 1.0));
  trajectory::append_hold(plan, 1.0);
  for (Law law : kAllLaws) {
    const ClosedLoopResult r = run_closed_loop(law, p, plant_at_start(true), plan, 1.0);
    EXPECT_TRUE(r.all_finite_and_limited) << controller::law_name(law);
    EXPECT_TRUE(r.any_saturation) << controller::law_name(law);
  }
}

TEST(Guards, RateSaturationKeepsTheCommandedDirection) {
  const LawParams p = controller::law_params(trep_model());
  const model::RobotState s = trep_model().initial_state;
  const controller::TaskReference far{Vec2(0.5, 0.5), Vec2::Zero(), Vec2::Zero()};
  model::ModelParams unlimited = params();
  unlimited.limits.dq_rad_s = Vec3::Constant(1e9);
  controller::RateCommand limited, free;
  controller::LawDiagnostics diag_limited, diag_free;
  controller::pivs_velocity(params(), p.velocity, s, far, limited, diag_limited);
  controller::pivs_velocity(unlimited, p.velocity, s, far, free, diag_free);
  ASSERT_TRUE(diag_limited.rate_saturated);
  EXPECT_FALSE(diag_free.rate_saturated);
  EXPECT_NEAR(limited.dq_ref.cwiseAbs().maxCoeff(), params().limits.dq_rad_s.maxCoeff(), 1e-12);
  EXPECT_NEAR(limited.dq_ref.normalized().dot(free.dq_ref.normalized()), 1.0, 1e-12);
}
