#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "trep/components/config.hpp"
#include "trep/model/model.hpp"

using namespace trep::model;

namespace {
const TrepModel& model() {
  static const TrepModel m = load_model(TREP_MODEL_FILE);
  return m;
}
const ModelParams& params() { return model().params; }

constexpr double kDiffStep = 1e-6;
constexpr double kDiffTolerance = 1e-7;  // central differences at h = 1e-6 on O(1) functions

Vec3 random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-M_PI, M_PI);
  return {u(rng), u(rng), u(rng)};
}
}  // namespace

TEST(ModelFile, FoldsLinksToModelMdValues) {
  // model.md's folded values (full precision given there).
  EXPECT_NEAR(params().links[0].com_m, 0.16 / 1.1, 1e-15);
  EXPECT_NEAR(params().links[0].inertia_kg_m2, 0.0052 / 1.1, 1e-15);
  EXPECT_NEAR(params().links[1].com_m, 0.0755625, 1e-15);
  EXPECT_NEAR(params().links[1].inertia_kg_m2, 6.21646875e-4, 1e-15);
  EXPECT_NEAR(params().links[2].com_m, 0.14, 1e-15);
  EXPECT_NEAR(params().links[2].inertia_kg_m2, 4.4e-3, 1e-15);
  EXPECT_DOUBLE_EQ(params().arm_mass_kg(), 2.9);
  EXPECT_DOUBLE_EQ(params().total_mass_kg(), 6.9);
}

TEST(Kinematics, InitialTipMatchesModelMd) {
  const Vec2 tip = tip_position(params(), 0.0, model().initial_state.q);
  EXPECT_NEAR(tip.x(), -0.20276, 5e-6);
  EXPECT_NEAR(tip.y(), 0.32388, 5e-6);
}

TEST(Kinematics, JacobianAndBiasMatchFiniteDifferences) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    RobotState s;
    s.q = random_q(rng);
    s.dq = random_q(rng);
    TipKinematics k;
    compute_tip_kinematics(params(), s, k);
    EXPECT_TRUE(k.J.isApprox(tip_jacobian(params(), s.q), 1e-14));
    for (int c = 0; c < 3; ++c) {
      Vec3 dq = Vec3::Zero();
      dq[c] = kDiffStep;
      const Vec2 numeric = (tip_position(params(), 0, s.q + dq) - tip_position(params(), 0, s.q - dq)) / (2 * kDiffStep);
      EXPECT_LT((numeric - k.J.col(c)).norm(), kDiffTolerance);
    }
    // d/dt (J q') at constant q' equals J' q'.
    const Mat23 J_ahead = tip_jacobian(params(), s.q + kDiffStep * s.dq);
    const Mat23 J_behind = tip_jacobian(params(), s.q - kDiffStep * s.dq);
    const Vec2 numeric_bias = (J_ahead - J_behind) * s.dq / (2 * kDiffStep);
    EXPECT_LT((numeric_bias - k.Jdot_dq).norm(), kDiffTolerance);
  }
}

TEST(Dynamics, CouplingRowIsTotalMassTimesCoMVelocity) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 q = random_q(rng), dq = random_q(rng);
    Dynamics d;
    compute_dynamics(params(), q, dq, d);
    const double com_x_rate = (com_position(params(), 0, q + kDiffStep * dq).x() -
                               com_position(params(), 0, q - kDiffStep * dq).x()) / (2 * kDiffStep);
    EXPECT_NEAR(d.H_bm * dq, params().total_mass_kg() * com_x_rate, 1e-7);
  }
}

TEST(Dynamics, CoriolisMatchesLagrangianDerivative) {
  // c = M'(q) q' - 1/2 d(q'^T M q')/dq for the full system (the cart row included).
  std::mt19937 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 q = random_q(rng), dq = random_q(rng);
    Vec4 dz;
    dz << 0.3, dq;
    const Mat4 Mdot = (mass_matrix(params(), q + kDiffStep * dq) - mass_matrix(params(), q - kDiffStep * dq)) /
                      (2 * kDiffStep);
    Vec4 grad = Vec4::Zero();
    for (int c = 0; c < 3; ++c) {
      Vec3 e = Vec3::Zero();
      e[c] = kDiffStep;
      grad[c + 1] = 0.5 * (dz.dot(mass_matrix(params(), q + e) * dz) - dz.dot(mass_matrix(params(), q - e) * dz)) /
                    (2 * kDiffStep);
    }
    const Vec4 c_numeric = Mdot * dz - grad;
    Dynamics d;
    compute_dynamics(params(), q, dq, d);
    EXPECT_NEAR(d.c_b, c_numeric[0], 1e-6);
    EXPECT_LT((d.c_m - c_numeric.tail<3>()).norm(), 1e-6);
  }
}

TEST(Dynamics, MassMatrixIsSymmetricPositiveDefinite) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 20; ++trial) {
    const Mat4 M = mass_matrix(params(), random_q(rng));
    EXPECT_TRUE(M.isApprox(M.transpose(), 1e-15));
    EXPECT_EQ(M.llt().info(), Eigen::Success);
  }
}

TEST(NullSpace, ProjectSignAtInitialPosture) {
  const Vec3 q0 = model().initial_state.q;
  const Mat23 J = tip_jacobian(params(), q0);
  Dynamics d;
  compute_dynamics(params(), q0, Vec3::Zero(), d);
  const Vec3 n = null_space_direction(J);
  EXPECT_LT((J * n).norm(), 1e-15);
  const double det = det_jvs(J, d.H_bm);
  // model.md: det J_vs < 0 over the scenario, and the project's n_bd gives H_bm n_bd = |det J_vs|.
  EXPECT_LT(det, 0.0);
  EXPECT_NEAR(d.H_bm * n, -det, 1e-15);
  EXPECT_NEAR(d.H_bm * n, std::abs(det), 1e-15);
}

TEST(ModelFile, BadValuesNameTheKey) {
  using trep::config::ConfigError;
  EXPECT_THROW(load_model("/nonexistent/model.yaml"), ConfigError);
  try {
    load_model("/nonexistent/model.yaml");
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.yaml"), std::string::npos);
  }
}
