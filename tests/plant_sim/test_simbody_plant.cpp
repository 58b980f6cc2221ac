#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "../support/analytic_plant.hpp"
#include "trep/model/model.hpp"
#include "trep/plant_sim/simbody_plant.hpp"

using namespace trep::model;
using trep::plant_sim::PlantOptions;
using trep::plant_sim::SimbodyPlant;

namespace {
const TrepModel& model() {
  static const TrepModel m = load_model(TREP_MODEL_FILE);
  return m;
}
const ModelParams& params() { return model().params; }

constexpr double kPeriodS = 1e-3;
constexpr int kRandomTrials = 100;
constexpr double kMassMatrixTolerance = 1e-9;   // [kg, kg m, kg m^2], absolute
constexpr double kCoriolisTolerance = 1e-9;     // [N, N m], absolute
constexpr double kTipTolerance = 1e-12;         // [m]
constexpr double kEnergyTolerance = 1e-12;      // [J], analytic vs Simbody energy at one state
constexpr double kEnergyDriftTolerance = 1e-6;  // relative, over 2 s at accuracy 1e-8
constexpr double kFrequencyTolerance = 0.01;    // relative
constexpr double kAccelerationTolerance = 1e-9;  // [m/s^2, rad/s^2]

PlantOptions conservative() {
  PlantOptions o;
  o.joint_friction = false;
  o.base_damping = false;
  o.torque_limits = false;
  return o;
}

RobotState random_state(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  std::uniform_real_distribution<double> rate(-5.0, 5.0);
  std::uniform_real_distribution<double> base(-0.01, 0.01);
  RobotState s;
  s.base_x_m = base(rng);
  s.base_dx_m_s = base(rng) * 10;
  s.q = {angle(rng), angle(rng), angle(rng)};
  s.dq = {rate(rng), rate(rng), rate(rng)};
  return s;
}

Vec4 velocities(const RobotState& s) {
  Vec4 dz;
  dz << s.base_dx_m_s, s.dq;
  return dz;
}
}  // namespace

TEST(SimbodyPlant, ResetRoundTripsStateAndTime) {
  SimbodyPlant plant(params(), PlantOptions{});
  std::mt19937 rng(3);
  const RobotState s = random_state(rng);
  plant.reset(s, 1.5);
  EXPECT_EQ(plant.time_s(), 1.5);
  const RobotState r = plant.state();
  EXPECT_EQ(r.base_x_m, s.base_x_m);
  EXPECT_EQ(r.base_dx_m_s, s.base_dx_m_s);
  EXPECT_EQ(r.q, s.q);
  EXPECT_EQ(r.dq, s.dq);
}

TEST(SimbodyPlant, StepsEndExactlyOnPeriodBoundaries) {
  SimbodyPlant plant(params(), PlantOptions{});
  plant.reset(model().initial_state);
  double t_s = 0;
  for (int k = 0; k < 50; ++k) {
    plant.step(Vec3(0.5, -0.3, 0.2), kPeriodS);
    t_s += kPeriodS;
    ASSERT_EQ(plant.time_s(), t_s);
  }
}

TEST(SimbodyPlant, MassMatrixCoriolisAndTipMatchAnalyticModel) {
  SimbodyPlant plant(params(), PlantOptions{});
  std::mt19937 rng(12345);
  for (int trial = 0; trial < kRandomTrials; ++trial) {
    const RobotState s = random_state(rng);
    plant.reset(s);
    const Mat4 M = mass_matrix(params(), s.q);
    EXPECT_LT((plant.mass_matrix() - M).cwiseAbs().maxCoeff(), kMassMatrixTolerance) << "trial " << trial;

    Dynamics d;
    compute_dynamics(params(), s.q, s.dq, d);
    Vec4 c;
    c << d.c_b, d.c_m;
    EXPECT_LT((plant.coriolis() - c).cwiseAbs().maxCoeff(), kCoriolisTolerance) << "trial " << trial;

    EXPECT_LT((plant.tip_position() - tip_position(params(), s.base_x_m, s.q)).norm(), kTipTolerance)
        << "trial " << trial;
    EXPECT_NEAR(plant.mechanical_energy(), trep::model::mechanical_energy(params(), s), kEnergyTolerance);
  }
}

TEST(SimbodyPlant, EnergyIsConservedWithoutFrictionDampingOrTorque) {
  SimbodyPlant plant(params(), conservative());
  RobotState s = model().initial_state;
  s.base_x_m = 0.003;
  s.base_dx_m_s = -0.02;
  s.dq = {0.8, -1.2, 1.5};
  plant.reset(s);
  const double e0_j = plant.mechanical_energy();
  ASSERT_GT(e0_j, 0);
  double max_drift = 0;
  for (int k = 0; k < 2000; ++k) {
    plant.step(Vec3::Zero(), kPeriodS);
    max_drift = std::max(max_drift, std::abs(plant.mechanical_energy() - e0_j) / e0_j);
  }
  EXPECT_LT(max_drift, kEnergyDriftTolerance);
  // The arm really moved (not a trivially resting system).
  EXPECT_GT((plant.state().q - s.q).norm(), 0.1);
}

TEST(SimbodyPlant, LockedArmBaseFrequencyIsSqrtStiffnessOverTotalMass) {
  PlantOptions o = conservative();
  o.lock_joints = true;
  SimbodyPlant plant(params(), o);
  RobotState s = model().initial_state;
  s.base_x_m = 0.001;
  plant.reset(s);

  std::vector<double> upward_crossings_s;
  double x_prev = plant.state().base_x_m;
  for (int k = 0; k < 4000; ++k) {
    const double t_prev = plant.time_s();
    plant.step(Vec3(1.0, -0.5, 0.5), kPeriodS);  // torques on locked joints must not matter
    const double x = plant.state().base_x_m;
    if (x_prev < 0 && x >= 0) upward_crossings_s.push_back(t_prev + kPeriodS * (-x_prev) / (x - x_prev));
    x_prev = x;
  }
  EXPECT_LT((plant.state().q - s.q).norm(), 1e-12);
  ASSERT_GE(upward_crossings_s.size(), 5u);
  const double period_s = (upward_crossings_s.back() - upward_crossings_s.front()) / (upward_crossings_s.size() - 1);
  const double expected_rad_s = std::sqrt(params().base_stiffness_n_m / params().total_mass_kg());
  EXPECT_NEAR(2 * M_PI / period_s / expected_rad_s, 1.0, kFrequencyTolerance);
}

TEST(SimbodyPlant, AccelerationAtPeriodStartUsesPreviousTorque) {
  SimbodyPlant plant(params(), PlantOptions{});
  RobotState s0 = model().initial_state;
  s0.base_x_m = 0.002;
  plant.reset(s0);

  const Vec3 D_m = params().joint_friction_n_m_s;
  const Vec4 damping(params().base_damping_n_s_m, D_m[0], D_m[1], D_m[2]);
  auto analytic = [&](const RobotState& s, const Vec3& tau_prev) {
    Dynamics d;
    compute_dynamics(params(), s.q, s.dq, d);
    Vec4 rhs;
    rhs << -d.c_b - params().base_stiffness_n_m * s.base_x_m, tau_prev - d.c_m;
    rhs -= damping.cwiseProduct(velocities(s));
    return Vec4(mass_matrix(params(), s.q).lu().solve(rhs));
  };

  // After reset: zero torque held.
  EXPECT_NEAR(plant.base_acceleration_m_s2(), analytic(s0, Vec3::Zero())[0], kAccelerationTolerance);

  Vec3 tau_prev = Vec3::Zero();
  for (int k = 0; k < 20; ++k) {
    const Vec3 command(1.5 * std::sin(0.3 * k), -1.0 + 0.1 * k, 0.8 * std::cos(0.2 * k));
    tau_prev = plant.step(command, kPeriodS);
    const RobotState s = plant.state();
    const Vec4 expected = analytic(s, tau_prev);
    EXPECT_NEAR(plant.base_acceleration_m_s2(), expected[0], kAccelerationTolerance) << "k " << k;
    EXPECT_LT((plant.generalized_acceleration() - expected).cwiseAbs().maxCoeff(), kAccelerationTolerance)
        << "k " << k;
  }
}

TEST(SimbodyPlant, TorqueCommandsAreClippedToModelLimits) {
  const Vec3 limit = params().limits.tau_nm;
  SimbodyPlant plant(params(), PlantOptions{});
  plant.reset(model().initial_state);

  const Vec3 inside = 0.5 * limit.cwiseProduct(Vec3(1, -1, 1));
  EXPECT_EQ(plant.step(inside, kPeriodS), inside);
  EXPECT_FALSE(plant.last_torque_limited());

  EXPECT_EQ(plant.step(limit, kPeriodS), limit);  // exactly at the limit is allowed
  EXPECT_FALSE(plant.last_torque_limited());

  const Vec3 over(limit[0] * 2, -limit[1] * 3, 0.1);
  EXPECT_EQ(plant.step(over, kPeriodS), Vec3(limit[0], -limit[1], 0.1));
  EXPECT_TRUE(plant.last_torque_limited());

  EXPECT_EQ(plant.step(inside, kPeriodS), inside);
  EXPECT_FALSE(plant.last_torque_limited());

  PlantOptions unlimited;
  unlimited.torque_limits = false;
  SimbodyPlant free_plant(params(), unlimited);
  free_plant.reset(model().initial_state);
  EXPECT_EQ(free_plant.step(over, kPeriodS), over);
  EXPECT_FALSE(free_plant.last_torque_limited());
}

TEST(SimbodyPlant, RejectsInvalidStepArguments) {
  SimbodyPlant plant(params(), PlantOptions{});
  plant.reset(model().initial_state);
  EXPECT_THROW(plant.step(Vec3(NAN, 0, 0), kPeriodS), std::invalid_argument);
  EXPECT_THROW(plant.step(Vec3::Zero(), 0.0), std::invalid_argument);
  EXPECT_EQ(plant.time_s(), 0.0);
}

namespace {
// The torque path must not change at all with the velocity servo (the torque laws' metrics stay
// bit-identical): 500 periods from this state, recorded with the plant before the servo became a
// force element (Debian 12's Simbody 3.7, this build's flags).
RobotState golden_start() {
  RobotState s = model().initial_state;
  s.base_x_m = 0.002;
  s.dq = {0.3, -0.2, 0.1};
  return s;
}
Vec3 golden_command(int k) { return {0.8 * std::sin(0.013 * k), -0.3 + 0.001 * k, 0.2 * std::cos(0.021 * k)}; }
constexpr int kGoldenPeriods = 500;
}  // namespace

TEST(SimbodyPlant, TorqueStepsAreBitIdenticalToThePlantBeforeTheServoForce) {
  PlantOptions o;
  o.velocity_servo = model().velocity_servo;  // configured, but never used here
  SimbodyPlant plant(params(), o);
  plant.reset(golden_start());
  for (int k = 0; k < kGoldenPeriods; ++k) plant.step(golden_command(k), kPeriodS);
  const RobotState r = plant.state();
  EXPECT_EQ(plant.time_s(), 0x1.0000000000003p-1);
  EXPECT_EQ(r.base_x_m, 0x1.1275e17144ffbp-8);
  EXPECT_EQ(r.base_dx_m_s, 0x1.cc98f71d0a8dfp-6);
  EXPECT_EQ(r.q, Vec3(0x1.798ff7a6c0de7p+1, -0x1.49b341bc7e301p+1, 0x1.bb583c0875912p+0));
  EXPECT_EQ(r.dq, Vec3(0x1.07ffd1c876dcap-1, 0x1.1b0e357dee71p+0, -0x1.9556f4473029ep+0));
  EXPECT_EQ(plant.base_acceleration_m_s2(), -0x1.91a5c39249218p+0);
}

// ---------------------------------------------------------------------------------------------
// Velocity mode: the joint rate servo

namespace {
PlantOptions with_servo() {
  PlantOptions o;
  o.velocity_servo = model().velocity_servo;
  return o;
}
}  // namespace

TEST(SimbodyPlantVelocityServo, StepResponseIsTenTimesFasterThanTheBaseMode) {
  // Time to 63 % of a joint-rate step, each joint alone from rest at q0 (others told 0): the
  // servo's bandwidth must be >= 10x the ~3 Hz base mode, i.e. time constant <= 1 / (2 pi 30 Hz).
  constexpr double kBaseModeHz = 3.0;
  constexpr double kMaxTimeConstantS = 1.0 / (2 * M_PI * 10 * kBaseModeHz);
  constexpr double kStepRadS = 0.04;  // small enough to stay below the torque limits (linear response)
  constexpr double kSampleS = 1e-4;
  constexpr double kSettledRelative = 0.02;  // within 2 % of the step after 50 ms (PI, base moving)
  SimbodyPlant plant(params(), with_servo());
  for (int j = 0; j < 3; ++j) {
    plant.reset(model().initial_state);
    Vec3 ref = Vec3::Zero();
    ref[j] = kStepRadS;
    double t63_s = -1;
    for (int k = 0; k < 500; ++k) {
      plant.step_velocity(ref, kSampleS);
      if (t63_s < 0 && plant.state().dq[j] >= (1 - std::exp(-1.0)) * kStepRadS) t63_s = plant.time_s();
      EXPECT_FALSE(plant.last_torque_limited());
    }
    ASSERT_GT(t63_s, 0) << "joint " << j;
    EXPECT_LT(t63_s, kMaxTimeConstantS) << "joint " << j;
    EXPECT_NEAR(plant.state().dq[j], kStepRadS, kSettledRelative * kStepRadS) << "joint " << j;
  }
}

TEST(SimbodyPlantVelocityServo, IntegralRemovesTheSteadyStateRateError) {
  // A constant rate against the joint friction and the loads of the moving arm (the base rings at
  // 3 Hz): the P part alone lags by load / kp on average; the integral takes the mean error to what
  // the slowly changing loads leave. Mean over the second second, from the joint angles:
  // q'_ref - (q(2 s) - q(1 s)) / 1 s.
  const Vec3 ref(0.3, -0.2, 0.25);
  constexpr int kPeriodsPerSecond = 1000;
  constexpr double kPiMeanErrorRadS = 1.5e-4;   // measured 6e-5 (the integral follows the posture's loads)
  constexpr double kPOnlyMeanErrorRadS = 5e-4;  // measured 1.2e-3 (joint 3's friction alone: 1.1e-3)
  auto mean_error = [&](const PlantOptions& options) {
    SimbodyPlant plant(params(), options);
    plant.reset(model().initial_state);
    for (int k = 0; k < kPeriodsPerSecond; ++k) plant.step_velocity(ref, kPeriodS);
    const Vec3 q1 = plant.state().q;
    for (int k = 0; k < kPeriodsPerSecond; ++k) plant.step_velocity(ref, kPeriodS);
    EXPECT_FALSE(plant.last_torque_limited());
    const double e = (ref - (plant.state().q - q1) / (kPeriodsPerSecond * kPeriodS)).cwiseAbs().maxCoeff();
    return e;
  };
  const double pi_error = mean_error(with_servo());
  EXPECT_LT(pi_error, kPiMeanErrorRadS);
  PlantOptions p_only = with_servo();
  p_only.velocity_servo.ki_n_m_rad.setZero();
  const double p_error = mean_error(p_only);
  EXPECT_GT(p_error, kPOnlyMeanErrorRadS);
  EXPECT_GT(p_error, 10 * pi_error);
}

TEST(SimbodyPlantVelocityServo, TorqueIsLimitedWithoutWindup) {
  SimbodyPlant plant(params(), with_servo());
  plant.reset(model().initial_state);
  const Vec3 ref(2.0, -2.0, 2.0);  // far more than the limits can reach in one period
  const Vec3 tau = plant.step_velocity(ref, kPeriodS);
  EXPECT_TRUE(plant.last_torque_limited());
  EXPECT_TRUE((tau.cwiseAbs().array() <= params().limits.tau_nm.array()).all());
  EXPECT_NEAR(std::abs(tau[0]), params().limits.tau_nm[0], 1e-12);  // clipped the whole period
  // Anti-windup: once there, the rates do not overshoot much although the torque sat at its limit
  // for tens of periods (with the error integrated meanwhile, the rates overshoot by ~23 %).
  constexpr double kMaxOvershoot = 0.1;
  double max_ratio = 0;
  bool left_the_limit = false;
  for (int k = 0; k < 300; ++k) {
    plant.step_velocity(ref, kPeriodS);
    left_the_limit = left_the_limit || !plant.last_torque_limited();
    max_ratio = std::max(max_ratio, (plant.state().dq.cwiseQuotient(ref)).maxCoeff());
  }
  EXPECT_TRUE(left_the_limit);
  EXPECT_LT(max_ratio, 1 + kMaxOvershoot);
  EXPECT_NEAR(plant.state().dq[0], ref[0], 0.02 * std::abs(ref[0]));
}

TEST(SimbodyPlantVelocityServo, IntegralPersistsOverVelocityStepsAndTorqueStepsAndResetClearIt) {
  const Vec3 ref(0.3, -0.2, 0.25);
  SimbodyPlant plant(params(), with_servo());
  plant.reset(model().initial_state);
  for (int k = 0; k < 300; ++k) plant.step_velocity(ref, kPeriodS);
  const RobotState s = plant.state();
  const Vec3 tau_kept = plant.step_velocity(ref, kPeriodS);

  // The same state without the integral (reset()) answers with a different torque: the integral
  // had built up against the friction.
  SimbodyPlant fresh(params(), with_servo());
  fresh.reset(s, 0.3);
  const Vec3 tau_fresh = fresh.step_velocity(ref, kPeriodS);
  constexpr double kIntegralTorqueNm = 1e-3;  // the integral holds ~0.01 N m (friction at these rates)
  EXPECT_GT((tau_kept - tau_fresh).cwiseAbs().maxCoeff(), kIntegralTorqueNm);

  // A torque step clears it: afterwards the plant behaves like one reset to the same state.
  plant.step(tau_kept, kPeriodS);
  SimbodyPlant after_reset(params(), with_servo());
  after_reset.reset(plant.state(), plant.time_s());
  EXPECT_EQ(plant.step_velocity(ref, kPeriodS), after_reset.step_velocity(ref, kPeriodS));
  EXPECT_EQ(plant.state().dq, after_reset.state().dq);
}

TEST(SimbodyPlantVelocityServo, StepsEndExactlyOnPeriodBoundariesAndRejectBadArguments) {
  SimbodyPlant plant(params(), with_servo());
  plant.reset(model().initial_state);
  double t_s = 0;
  for (int k = 0; k < 20; ++k) {
    plant.step_velocity(Vec3(0.1, -0.1, 0.2), kPeriodS);
    t_s += kPeriodS;
    ASSERT_EQ(plant.time_s(), t_s);
  }
  // Any period works (the servo is continuous).
  plant.step_velocity(Vec3(0.1, -0.1, 0.2), 0.37e-3);
  t_s += 0.37e-3;
  ASSERT_EQ(plant.time_s(), t_s);
  const RobotState before = plant.state();
  EXPECT_THROW(plant.step_velocity(Vec3(NAN, 0, 0), kPeriodS), std::invalid_argument);
  EXPECT_THROW(plant.step_velocity(Vec3(0, INFINITY, 0), kPeriodS), std::invalid_argument);
  EXPECT_THROW(plant.step_velocity(Vec3::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(plant.step_velocity(Vec3::Zero(), NAN), std::invalid_argument);
  EXPECT_EQ(plant.time_s(), t_s);
  EXPECT_EQ(plant.state().dq, before.dq);
  SimbodyPlant no_servo(params(), PlantOptions{});
  no_servo.reset(model().initial_state);
  EXPECT_THROW(no_servo.step_velocity(Vec3::Zero(), kPeriodS), std::invalid_argument);
  PlantOptions bad = with_servo();
  bad.servo_min_steps_per_period = 0;
  EXPECT_THROW(SimbodyPlant(params(), bad), std::invalid_argument);
}

TEST(SimbodyPlantVelocityServo, MatchesTheAnalyticPlantInVelocityMode) {
  // The same continuous law integrated independently: Simbody with the closed-form integral inside
  // its error-controlled integrator, the analytic plant by fixed-step RK4 with the integral as a state.
  // Both clip and run the same period-end anti-windup; the reference clips joint 1 for a while.
  constexpr double kPositionTolerance = 1e-7;  // [m, rad] after 0.5 s (measured 6e-9)
  constexpr double kRateTolerance = 2e-6;      // [m/s, rad/s] (measured 5e-7: the fast servo mode's residue)
  constexpr double kBaseAccelerationTolerance = 1e-4;  // [m/s^2] (measured 3e-5)
  // Period-average torque [N m]: the clipping on/off kinks are where both integrators are least
  // accurate (Simbody's tolerance is servo_integrator_accuracy there).
  constexpr double kTorqueTolerance = 5e-4;      // any period (measured 2.2e-4 at a clipping onset)
  constexpr double kMeanTorqueTolerance = 2e-5;  // over all periods (measured ~4e-6)
  SimbodyPlant plant(params(), with_servo());
  RobotState s0 = model().initial_state;
  s0.base_x_m = 0.002;
  plant.reset(s0);
  trep::test_support::AnalyticPlant analytic;
  analytic.params = params();
  analytic.state = s0;
  analytic.set_velocity_servo(model().velocity_servo);
  int limited_periods = 0;
  double sum_diff_nm = 0;
  constexpr int kPeriods = 500;
  for (int k = 0; k < kPeriods; ++k) {
    Vec3 ref(0.5 * std::sin(0.02 * k), -0.4 * std::cos(0.03 * k), 0.3);
    if (k >= 100 && k < 130) ref[0] = 3.0;  // beyond what joint 1's torque limit reaches in 30 ms
    const Vec3 tau_sim = plant.step_velocity(ref, kPeriodS);
    const Vec3 tau_analytic = analytic.step_velocity(ref, kPeriodS);
    const double diff_nm = (tau_sim - tau_analytic).cwiseAbs().maxCoeff();
    ASSERT_LT(diff_nm, kTorqueTolerance) << "k " << k;
    sum_diff_nm += diff_nm;
    ASSERT_EQ(plant.last_torque_limited(), analytic.servo.last_limited()) << "k " << k;
    limited_periods += plant.last_torque_limited();
  }
  EXPECT_GT(limited_periods, 10);
  EXPECT_LT(sum_diff_nm / kPeriods, kMeanTorqueTolerance);
  const RobotState a = analytic.state, b = plant.state();
  EXPECT_NEAR(a.base_x_m, b.base_x_m, kPositionTolerance);
  EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), kPositionTolerance);
  EXPECT_NEAR(a.base_dx_m_s, b.base_dx_m_s, kRateTolerance);
  EXPECT_LT((a.dq - b.dq).cwiseAbs().maxCoeff(), kRateTolerance);
  // x_b'' at the period boundary: both under the servo torque of the period's end.
  EXPECT_NEAR(plant.base_acceleration_m_s2(), analytic.base_acceleration(), kBaseAccelerationTolerance);
}

TEST(SimbodyPlantVelocityServo, OnePeriodCostsAFewIntegratorSteps) {
  // The point of the force element: a velocity step is about three integrator steps, not the ten
  // re-initialised sub-steps of a 10 kHz digital servo (50 realizations per period).
  constexpr double kMaxMeanRealizations = 20;    // measured 15.0 on this motion
  constexpr std::int64_t kMaxRealizations = 40;  // in any one period (measured 33)
  SimbodyPlant plant(params(), with_servo());
  plant.reset(model().initial_state);
  plant.step_velocity(Vec3::Zero(), kPeriodS);  // the switch into velocity mode re-initialises once
  const auto start = plant.integrator_counts();
  std::int64_t max_realizations = 0;
  constexpr int kPeriods = 1000;
  for (int k = 0; k < kPeriods; ++k) {
    const auto before = plant.integrator_counts();
    plant.step_velocity(Vec3(0.8 * std::sin(0.004 * k), -0.6 * std::sin(0.005 * k), 0.7 * std::cos(0.003 * k)), kPeriodS);
    max_realizations = std::max(max_realizations, plant.integrator_counts().realizations - before.realizations);
  }
  const double mean = static_cast<double>(plant.integrator_counts().realizations - start.realizations) / kPeriods;
  EXPECT_LT(mean, kMaxMeanRealizations);
  EXPECT_LE(max_realizations, kMaxRealizations);
}
