#include "trep/controller/pivs.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "law_common.hpp"

namespace trep::controller {
namespace {

struct LawEntry {
  Law law;
  const char* name;
};
constexpr LawEntry kLaws[] = {{Law::Pivs, "pivs"},
                              {Law::Pinv, "pinv"},
                              {Law::PivsVelocity, "pivs_velocity"},
                              {Law::PinvVelocity, "pinv_velocity"},
                              {Law::Scvs, "scvs"},
                              {Law::PivsSr, "pivs_sr"}};

}  // namespace

Law parse_law(const std::string& name) {
  std::string known;
  for (const LawEntry& e : kLaws) {
    if (name == e.name) return e.law;
    known += known.empty() ? e.name : std::string(", ") + e.name;
  }
  throw std::invalid_argument("unknown control law '" + name + "' (known: " + known + ")");
}

const char* law_name(Law law) {
  for (const LawEntry& e : kLaws)
    if (e.law == law) return e.name;
  return "unknown";
}

bool uses_friction_model(Law law) { return law == Law::PivsSr; }

void pivs_torque(const model::ModelParams& params, const PivsGains& gains, const model::RobotState& state,
                 double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag) {
  // PIVS is pivs_sr with its extra terms off: one code path, so the two cannot drift apart.
  static constexpr PivsSrParams kPlainPivs{model::PivsSrGains{}, DlsUse::Never};
  pivs_sr_torque(params, gains, kPlainPivs, FrictionModel{}, state, base_ddx_m_s2, ref, command, diag);
}

namespace detail {

bool finite(const model::RobotState& s) {
  return std::isfinite(s.base_x_m) && std::isfinite(s.base_dx_m_s) && s.q.allFinite() && s.dq.allFinite();
}

bool finite(const TaskReference& r) { return r.x_d.allFinite() && r.v_d.allFinite() && r.a_d.allFinite(); }

double sigma_min(const Eigen::Matrix2d& JJt) {
  const double half_trace = 0.5 * (JJt(0, 0) + JJt(1, 1));
  const double half_gap = 0.5 * (JJt(0, 0) - JJt(1, 1));
  const double sigma_max2 = half_trace + std::sqrt(half_gap * half_gap + JJt(0, 1) * JJt(0, 1));
  if (!(sigma_max2 > 0)) return 0.0;
  // det / sigma_max^2 avoids the cancellation of half_trace - root near the singularity.
  return std::sqrt(std::max(0.0, JJt.determinant()) / sigma_max2);
}

model::Mat32 damped_pinv(const model::Mat23& J, const Eigen::Matrix2d& JJt, double lambda2) {
  return J.transpose() * (JJt + lambda2 * Eigen::Matrix2d::Identity()).inverse();
}

double scheduled_damping2(double sigma, double threshold, double lambda_max) {
  if (!(sigma < threshold)) return 0.0;
  const double ratio = sigma / threshold;
  return lambda_max * lambda_max * (1.0 - ratio * ratio);
}

void prepare(const model::ModelParams& params, const model::RobotState& state, const TaskReference& ref, Frame& frame,
             LawDiagnostics& diag) {
  model::compute_tip_kinematics(params, state, frame.kin);
  model::compute_dynamics(params, state.q, state.dq, frame.dyn);
  diag.x = frame.kin.p_WE;
  diag.v = model::tip_velocity(frame.kin, state);
  diag.tip_error = ref.x_d - diag.x;
  frame.JJt = frame.kin.J * frame.kin.J.transpose();
  diag.det_jjt = frame.JJt.determinant();
  diag.sigma_min_m = sigma_min(frame.JJt);
  diag.null_space_dir = model::null_space_direction(frame.kin.J);
  diag.det_jvs = model::det_jvs(frame.kin.J, frame.dyn.H_bm);
  diag.reactionless_kg_m_s = std::abs(frame.dyn.H_bm.dot(state.dq.transpose()));
  // Smooth regularization near an exact singularity, where (J J^T)^-1 would blow up.
  const double guard2 = scheduled_damping2(diag.sigma_min_m, kSingularGuardSigma_m, kSingularGuardSigma_m);
  diag.singular_guard = guard2 > 0;
  frame.J_pinv = guard2 > 0 ? damped_pinv(frame.kin.J, frame.JJt, guard2)
                            : model::Mat32(frame.kin.J.transpose() * frame.JJt.inverse());
}

void limit_torque(const model::ModelParams& params, const model::RobotState& state, const Vec3& tau, const Vec3& qdd,
                  TorqueCommand& command, LawDiagnostics& diag) {
  if (!tau.allFinite() || !qdd.allFinite()) {
    diag.nonfinite_guard = true;
    command.qdd_ref.setZero();
    command.tau = model::safe_stop_torque(params, state.dq);
    return;
  }
  command.qdd_ref = qdd;
  command.tau = tau.cwiseMax(-params.limits.tau_nm).cwiseMin(params.limits.tau_nm);
  diag.torque_saturated = (command.tau.array() != tau.array()).any();
}

void limit_rate(const model::ModelParams& params, const Vec3& dq, RateCommand& command, LawDiagnostics& diag) {
  if (!dq.allFinite()) {
    diag.nonfinite_guard = true;
    command.dq_ref.setZero();
    return;
  }
  // One factor for all joints keeps the commanded direction (tip motion and self-motion balance).
  const double scale = (params.limits.dq_rad_s.array() / dq.array().abs()).minCoeff();
  diag.rate_saturated = scale < 1.0;
  command.dq_ref = diag.rate_saturated ? Vec3(dq * scale) : dq;
}

}  // namespace detail
}  // namespace trep::controller
