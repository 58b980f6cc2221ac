#include "trep/model/model.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>

namespace trep::model {
namespace {

Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }
Vec2 unit_perp(double angle) { return {-std::sin(angle), std::cos(angle)}; }

// Lever of absolute angle j in the position of link i's CoM: L_j before the link, c_i on it.
double lever(const ModelParams& p, int i, int j) {
  return j < i ? p.links[j].length_m : p.links[i].com_m;
}

// d p_ci / dq (2x3) for link i's CoM.
Mat23 com_jacobian(const ModelParams& p, const Vec3& theta, int i) {
  Mat23 Jc = Mat23::Zero();
  for (int k = 0; k <= i; ++k)
    for (int j = k; j <= i; ++j) Jc.col(k) += lever(p, i, j) * unit_perp(theta[j]);
  return Jc;
}

}  // namespace

LinkParams fold_link(double length_m, double bar_mass_kg, double end_mass_kg) {
  LinkParams l;
  l.length_m = length_m;
  l.mass_kg = bar_mass_kg + end_mass_kg;
  l.com_m = (bar_mass_kg * length_m / 2 + end_mass_kg * length_m) / l.mass_kg;
  const double bar_offset = length_m / 2 - l.com_m;
  const double end_offset = length_m - l.com_m;
  l.inertia_kg_m2 = bar_mass_kg * length_m * length_m / 12 + bar_mass_kg * bar_offset * bar_offset +
                    end_mass_kg * end_offset * end_offset;
  return l;
}

Vec3 absolute_angles(const Vec3& q) { return {q[0], q[0] + q[1], q[0] + q[1] + q[2]}; }

Vec2 tip_position(const ModelParams& p, double base_x_m, const Vec3& q) {
  const Vec3 theta = absolute_angles(q);
  Vec2 tip(base_x_m, 0.0);
  for (int j = 0; j < 3; ++j) tip += p.links[j].length_m * unit(theta[j]);
  return tip;
}

std::array<Vec2, 4> joint_positions(const ModelParams& p, double base_x_m, const Vec3& q) {
  const Vec3 theta = absolute_angles(q);
  std::array<Vec2, 4> points;
  points[0] = Vec2(base_x_m, 0.0);
  for (int j = 0; j < 3; ++j) points[j + 1] = points[j] + p.links[j].length_m * unit(theta[j]);
  return points;
}

Mat23 tip_jacobian(const ModelParams& p, const Vec3& q) {
  const Vec3 theta = absolute_angles(q);
  Mat23 J = Mat23::Zero();
  for (int k = 0; k < 3; ++k)
    for (int j = k; j < 3; ++j) J.col(k) += p.links[j].length_m * unit_perp(theta[j]);
  return J;
}

void compute_tip_kinematics(const ModelParams& p, const RobotState& s, TipKinematics& out) {
  const Vec3 theta = absolute_angles(s.q);
  const Vec3 omega = absolute_angles(s.dq);
  out.p_WE = Vec2(s.base_x_m, 0.0);
  out.J.setZero();
  out.Jdot_dq.setZero();
  for (int j = 0; j < 3; ++j) {
    const double L = p.links[j].length_m;
    out.p_WE += L * unit(theta[j]);
    out.Jdot_dq -= L * omega[j] * omega[j] * unit(theta[j]);
    for (int k = 0; k <= j; ++k) out.J.col(k) += L * unit_perp(theta[j]);
  }
}

Vec2 tip_velocity(const TipKinematics& k, const RobotState& s) {
  return Vec2(s.base_dx_m_s, 0.0) + k.J * s.dq;
}

void compute_dynamics(const ModelParams& p, const Vec3& q, const Vec3& dq, Dynamics& out) {
  const Vec3 theta = absolute_angles(q);
  const Vec3 omega = absolute_angles(dq);
  out.H_b = p.total_mass_kg();
  out.H_bm.setZero();
  out.H_m.setZero();
  out.c_m.setZero();
  out.c_b = 0;
  for (int i = 0; i < 3; ++i) {
    const LinkParams& link = p.links[i];
    const Mat23 Jc = com_jacobian(p, theta, i);
    Vec2 bias = Vec2::Zero();  // J_ci' q' : centripetal acceleration of the CoM
    for (int j = 0; j <= i; ++j) bias -= lever(p, i, j) * omega[j] * omega[j] * unit(theta[j]);
    Vec3 J_omega = Vec3::Zero();
    J_omega.head(i + 1).setOnes();
    out.H_m.noalias() += link.mass_kg * Jc.transpose() * Jc;
    out.H_m.noalias() += link.inertia_kg_m2 * J_omega * J_omega.transpose();
    out.H_bm += link.mass_kg * Jc.row(0);
    out.c_m.noalias() += link.mass_kg * Jc.transpose() * bias;
    out.c_b += link.mass_kg * bias.x();
  }
}

Mat4 mass_matrix(const ModelParams& p, const Vec3& q) {
  Dynamics d;
  compute_dynamics(p, q, Vec3::Zero(), d);
  Mat4 M;
  M(0, 0) = d.H_b;
  M.block<1, 3>(0, 1) = d.H_bm;
  M.block<3, 1>(1, 0) = d.H_bm.transpose();
  M.block<3, 3>(1, 1) = d.H_m;
  return M;
}

Vec2 com_position(const ModelParams& p, double base_x_m, const Vec3& q) {
  const Vec3 theta = absolute_angles(q);
  Vec2 weighted = p.cart_mass_kg * Vec2(base_x_m, 0.0);
  for (int i = 0; i < 3; ++i) {
    Vec2 pc(base_x_m, 0.0);
    for (int j = 0; j <= i; ++j) pc += lever(p, i, j) * unit(theta[j]);
    weighted += p.links[i].mass_kg * pc;
  }
  return weighted / p.total_mass_kg();
}

double mechanical_energy(const ModelParams& p, const RobotState& s) {
  const Mat4 M = mass_matrix(p, s.q);
  Vec4 dz;
  dz << s.base_dx_m_s, s.dq;
  return 0.5 * dz.dot(M * dz) + 0.5 * p.base_stiffness_n_m * s.base_x_m * s.base_x_m;
}

Vec3 null_space_direction(const Mat23& J) {
  const Vec3 J_x = J.row(0).transpose();
  const Vec3 J_y = J.row(1).transpose();
  return J_y.cross(J_x);
}

double det_jvs(const Mat23& J, const RowVec3& H_bm) {
  Mat3 J_vs;
  J_vs.topRows<2>() = J;
  J_vs.row(2) = H_bm;
  return J_vs.determinant();
}

Vec3 safe_stop_torque(const ModelParams& p, const Vec3& dq) {
  if (!dq.allFinite()) return Vec3::Zero();
  return (-kSafeStopDamping_n_m_s_rad * dq).cwiseMax(-p.limits.tau_nm).cwiseMin(p.limits.tau_nm);
}

}  // namespace trep::model
