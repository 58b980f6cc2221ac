#include "trep/controller/pivs.hpp"

#include <Eigen/LU>

#include <cmath>
#include <stdexcept>

namespace trep::controller {
namespace {

bool finite(const model::RobotState& s) {
  return std::isfinite(s.base_x_m) && std::isfinite(s.base_dx_m_s) && s.q.allFinite() && s.dq.allFinite();
}

bool finite(const TaskReference& r) { return r.x_d.allFinite() && r.v_d.allFinite() && r.a_d.allFinite(); }

// Damping gain of the guard's safe torque [N m s/rad].
constexpr double kSafeDamping = 0.5;

}  // namespace

Law parse_law(const std::string& name) {
  if (name == "pivs") return Law::Pivs;
  if (name == "pinv") return Law::Pinv;
  throw std::invalid_argument("unknown control law '" + name + "' (known: pivs, pinv)");
}

const char* law_name(Law law) { return law == Law::Pivs ? "pivs" : "pinv"; }

double law_b_b(Law law, const model::TaskGains& gains) { return law == Law::Pivs ? gains.b_b : 0.0; }

Vec3 safe_torque(const model::ModelParams& params, const Vec3& dq) {
  if (!dq.allFinite()) return Vec3::Zero();
  return (-kSafeDamping * dq).cwiseMax(-params.limits.tau_nm).cwiseMin(params.limits.tau_nm);
}

void pivs_torque(const model::ModelParams& params, const PivsGains& gains, const model::RobotState& state,
                 double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag) {
  diag = LawDiagnostics{};
  if (!finite(state) || !finite(ref) || !std::isfinite(base_ddx_m_s2)) {
    diag.nonfinite_guard = true;
    command.qdd_ref.setZero();
    command.tau = safe_torque(params, state.dq);
    return;
  }
  model::TipKinematics kin;
  model::compute_tip_kinematics(params, state, kin);
  model::Dynamics dyn;
  model::compute_dynamics(params, state.q, state.dq, dyn);

  diag.x = kin.p_WE;
  diag.v = model::tip_velocity(kin, state);
  diag.tip_error = ref.x_d - diag.x;
  const Vec2 a_ref = ref.a_d + gains.K_v * (ref.v_d - diag.v) + gains.K_p * diag.tip_error;

  const Eigen::Matrix2d JJt = kin.J * kin.J.transpose();
  diag.det_jjt = JJt.determinant();
  const model::Mat32 J_pinv = kin.J.transpose() * JJt.inverse();
  diag.null_space_dir = model::null_space_direction(kin.J);
  diag.det_jvs = model::det_jvs(kin.J, dyn.H_bm);
  diag.added_damping_kg_s = gains.b_b * dyn.H_bm.dot(diag.null_space_dir.transpose());
  diag.damping_nonpositive = gains.b_b != 0 && diag.added_damping_kg_s <= 0;

  command.qdd_ref.noalias() = J_pinv * (a_ref - kin.Jdot_dq);
  command.qdd_ref += gains.b_b * state.base_dx_m_s * diag.null_space_dir;
  Vec3 tau = dyn.c_m + dyn.H_bm.transpose() * base_ddx_m_s2;
  tau.noalias() += dyn.H_m * command.qdd_ref;
  if (!tau.allFinite()) {
    diag.nonfinite_guard = true;
    command.qdd_ref.setZero();
    command.tau = safe_torque(params, state.dq);
    return;
  }
  command.tau = tau.cwiseMax(-params.limits.tau_nm).cwiseMin(params.limits.tau_nm);
  diag.torque_saturated = (command.tau.array() != tau.array()).any();
}

}  // namespace trep::controller
