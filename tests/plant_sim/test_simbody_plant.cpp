#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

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
