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

TEST(SimbodyPlantVelocityServo, TorqueIsLimitedWithoutWindup) {
  SimbodyPlant plant(params(), with_servo());
  plant.reset(model().initial_state);
  const Vec3 ref(2.0, -2.0, 2.0);  // far more than the limits can reach in one period
  const Vec3 tau = plant.step_velocity(ref, kPeriodS);
  EXPECT_TRUE(plant.last_torque_limited());
  EXPECT_TRUE((tau.cwiseAbs().array() <= params().limits.tau_nm.array()).all());
  // Anti-windup: once there, the rates do not overshoot much although the torque sat at its limit.
  constexpr double kMaxOvershoot = 0.1;
  double max_ratio = 0;
  for (int k = 0; k < 300; ++k) {
    plant.step_velocity(ref, kPeriodS);
    max_ratio = std::max(max_ratio, (plant.state().dq.cwiseQuotient(ref)).maxCoeff());
  }
  EXPECT_LT(max_ratio, 1 + kMaxOvershoot);
  EXPECT_NEAR(plant.state().dq[0], ref[0], 0.02 * std::abs(ref[0]));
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
  EXPECT_THROW(plant.step_velocity(Vec3(NAN, 0, 0), kPeriodS), std::invalid_argument);
  EXPECT_THROW(plant.step_velocity(Vec3::Zero(), 0.0), std::invalid_argument);
  EXPECT_THROW(plant.step_velocity(Vec3::Zero(), 0.25e-4), std::invalid_argument);  // not whole servo samples
  EXPECT_EQ(plant.time_s(), t_s);
  SimbodyPlant no_servo(params(), PlantOptions{});
  no_servo.reset(model().initial_state);
  EXPECT_THROW(no_servo.step_velocity(Vec3::Zero(), kPeriodS), std::invalid_argument);
}

TEST(SimbodyPlantVelocityServo, MatchesTheAnalyticPlantInVelocityMode) {
  // Same servo object type on both plants: the trajectories agree to the integrators' accuracy.
  constexpr double kStateTolerance = 1e-9;   // [m, rad, m/s, rad/s] after 0.3 s (measured ~1e-14)
  constexpr double kTorqueTolerance = 1e-9;  // [N m] per period (measured ~4e-13)
  SimbodyPlant plant(params(), with_servo());
  RobotState s0 = model().initial_state;
  s0.base_x_m = 0.002;
  plant.reset(s0);
  trep::test_support::AnalyticPlant analytic;
  analytic.params = params();
  analytic.state = s0;
  analytic.set_velocity_servo(model().velocity_servo);
  for (int k = 0; k < 300; ++k) {
    const Vec3 ref(0.5 * std::sin(0.02 * k), -0.4 * std::cos(0.03 * k), 0.3);
    const Vec3 tau_sim = plant.step_velocity(ref, kPeriodS);
    const Vec3 tau_analytic = analytic.step_velocity(ref, kPeriodS);
    ASSERT_LT((tau_sim - tau_analytic).cwiseAbs().maxCoeff(), kTorqueTolerance) << "k " << k;
  }
  const RobotState a = analytic.state, b = plant.state();
  EXPECT_NEAR(a.base_x_m, b.base_x_m, kStateTolerance);
  EXPECT_NEAR(a.base_dx_m_s, b.base_dx_m_s, kStateTolerance);
  EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), kStateTolerance);
  EXPECT_LT((a.dq - b.dq).cwiseAbs().maxCoeff(), kStateTolerance);
}
