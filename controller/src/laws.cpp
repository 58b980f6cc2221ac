#include "trep/controller/laws.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>

#include "law_common.hpp"

namespace trep::controller {
namespace {

using detail::Frame;

// v'_ref of (21): the tracking part of the resolved-acceleration laws, split into feed-forward
// and feedback (pivs_sr damps the feedback only).
struct TaskAcceleration {
  Vec2 feedforward = Vec2::Zero();  // v'_d
  Vec2 feedback = Vec2::Zero();     // K_v (v_d - v) + K_p (x_d - x)
};

TaskAcceleration task_acceleration(const PivsGains& gains, const TaskReference& ref, const LawDiagnostics& diag) {
  return {ref.a_d, gains.K_v * (ref.v_d - diag.v) + gains.K_p * diag.tip_error};
}

bool finite_inputs(const model::RobotState& state, const TaskReference& ref, double base_ddx_m_s2) {
  return detail::finite(state) && detail::finite(ref) && std::isfinite(base_ddx_m_s2);
}

void torque_guard(const model::ModelParams& params, const model::RobotState& state, TorqueCommand& command,
                  LawDiagnostics& diag) {
  diag.nonfinite_guard = true;
  command.qdd_ref.setZero();
  command.tau = model::safe_stop_torque(params, state.dq);
}

// tau = H_m q'' + c_m + H_bm^T x_b'' (paper (23), the arm rows of (1)).
Vec3 inverse_dynamics(const model::Dynamics& dyn, const Vec3& qdd, double base_ddx_m_s2) {
  Vec3 tau = dyn.c_m + dyn.H_bm.transpose() * base_ddx_m_s2;
  tau.noalias() += dyn.H_m * qdd;
  return tau;
}

}  // namespace

LawParams law_params(const model::TrepModel& model) {
  LawParams p;
  p.pivs = model.gains;
  p.velocity = model.velocity_gains;
  p.scvs = model.scvs;
  p.pivs_sr.gains = model.pivs_sr;
  return p;
}

CommandMode law_mode(Law law) {
  return law == Law::PivsVelocity || law == Law::PinvVelocity ? CommandMode::Velocity : CommandMode::Torque;
}

double law_b_b(Law law, const LawParams& params) {
  switch (law) {
    case Law::Pinv:
    case Law::PinvVelocity: return 0.0;
    case Law::PivsVelocity: return params.velocity.b_b;
    default: return params.pivs.b_b;
  }
}

void pivs_sr_torque(const model::ModelParams& params, const PivsGains& gains, const PivsSrParams& sr,
                    const FrictionModel& friction, const model::RobotState& state, double base_ddx_m_s2,
                    const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag) {
  diag = LawDiagnostics{};
  if (!finite_inputs(state, ref, base_ddx_m_s2)) return torque_guard(params, state, command, diag);
  Frame f;
  detail::prepare(params, state, ref, f, diag);
  diag.added_damping_kg_s = gains.b_b * f.dyn.H_bm.dot(diag.null_space_dir.transpose());
  diag.damping_nonpositive = gains.b_b != 0 && diag.added_damping_kg_s <= 0;

  const TaskAcceleration a = task_acceleration(gains, ref, diag);
  const bool use_dls = sr.dls == DlsUse::Always || (sr.dls == DlsUse::WithoutFrictionModel && !friction.valid);
  const double lambda2 =
      use_dls ? detail::scheduled_damping2(diag.sigma_min_m, sr.gains.dls_sigma_threshold_m, sr.gains.dls_lambda_max_m)
              : 0.0;
  diag.dls_damping_m = std::sqrt(lambda2);

  Vec3 qdd;
  if (lambda2 > 0) {
    // DLS on the feedback only: the feed-forward keeps the exact path, the error feedback along
    // the near-singular direction is what J+ amplifies into the spike (issue 4).
    qdd.noalias() = f.J_pinv * (a.feedforward - f.kin.Jdot_dq);
    qdd.noalias() += detail::damped_pinv(f.kin.J, f.JJt, lambda2) * a.feedback;
  } else {
    qdd.noalias() = f.J_pinv * (a.feedforward + a.feedback - f.kin.Jdot_dq);  // (22)
  }
  qdd += gains.b_b * state.base_dx_m_s * diag.null_space_dir;
  diag.null_damping_1_s = sr.gains.k_n_1_s;
  if (diag.null_damping_1_s != 0) {
    // Self-motion damping (Hsu, Hauser & Sastry 1989), exactly in the null space: J (I - J+ J) = 0.
    const model::Mat3 P_null = model::Mat3::Identity() - f.J_pinv * f.kin.J;
    Vec3 self_motion = P_null * state.dq;
    if (sr.gains.damp_toward_vibration_rate) self_motion -= gains.b_b * state.base_x_m * diag.null_space_dir;
    qdd.noalias() -= diag.null_damping_1_s * self_motion;
  }
  Vec3 tau = inverse_dynamics(f.dyn, qdd, base_ddx_m_s2);  // (23)-(24)
  // Friction feed-forward cancels the plant's -D_m q' (an identified estimate D^_m).
  if (friction.valid) tau += friction.viscous_n_m_s_rad.cwiseProduct(state.dq);
  detail::limit_torque(params, state, tau, qdd, command, diag);
}

void pivs_velocity(const model::ModelParams& params, const VelocityLawGains& gains, const model::RobotState& state,
                   const TaskReference& ref, RateCommand& command, LawDiagnostics& diag) {
  diag = LawDiagnostics{};
  if (!detail::finite(state) || !detail::finite(ref)) {
    diag.nonfinite_guard = true;
    command.dq_ref.setZero();
    return;
  }
  Frame f;
  detail::prepare(params, state, ref, f, diag);
  diag.added_damping_kg_s = gains.b_b * f.dyn.H_bm.dot(diag.null_space_dir.transpose());
  diag.damping_nonpositive = gains.b_b != 0 && diag.added_damping_kg_s <= 0;
  const Vec2 v_ref = ref.v_d + gains.K_p * diag.tip_error;  // (25)
  Vec3 dq = f.J_pinv * v_ref;
  dq += gains.b_b * state.base_x_m * diag.null_space_dir;  // (26)
  detail::limit_rate(params, dq, command, diag);
}

void scvs_torque(const model::ModelParams& params, const PivsGains& task, const ScvsGains& gains,
                 const model::RobotState& state, double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command,
                 LawDiagnostics& diag) {
  diag = LawDiagnostics{};
  if (!finite_inputs(state, ref, base_ddx_m_s2)) return torque_guard(params, state, command, diag);
  Frame f;
  detail::prepare(params, state, ref, f, diag);

  // adj(J_vs') for rows r0 = J_y, r1 = J_x, r2 = H_bm: columns r1 x r2, r2 x r0, r0 x r1 (= n_bd).
  const Vec3 J_x = f.kin.J.row(0).transpose();
  const Vec3 J_y = f.kin.J.row(1).transpose();
  const Vec3 H_bm = f.dyn.H_bm.transpose();
  const Vec3 adj_y = J_x.cross(H_bm);  // multiplies the Y row of the right-hand side
  const Vec3 adj_x = H_bm.cross(J_y);  // multiplies the X row
  const Vec3& adj_b = diag.null_space_dir;
  const double D = H_bm.dot(adj_b);  // det J_vs' = -det J_vs

  const TaskAcceleration a = task_acceleration(task, ref, diag);
  const Vec2 a_ref = a.feedforward + a.feedback;  // v'_ref of (21)
  const double qdd_star_d = a_ref.norm();         // q''*_d
  const Vec2 t_star = qdd_star_d > 0 ? Vec2(a_ref / qdd_star_d) : Vec2::Zero();
  const Vec3 n_m = adj_x * t_star.x() + adj_y * t_star.y();  // (13), reactionless
  const Vec3 n_b = -(adj_x * f.kin.Jdot_dq.x() + adj_y * f.kin.Jdot_dq.y()) +
                   adj_b * (gains.G_b_kg_s * state.base_dx_m_s);  // (13), vibration

  diag.scvs_switched = !(std::abs(D) >= gains.det_switch_kg_m3);
  const double b_m = diag.scvs_switched ? gains.b_m_near_1_kg_m3 * qdd_star_d : qdd_star_d / D;  // (15)
  const double b_b = diag.scvs_switched ? gains.b_b_near_1_kg_m3 : 1.0 / D;                      // (16)
  diag.added_damping_kg_s = b_b * D * gains.G_b_kg_s;
  diag.damping_nonpositive = gains.G_b_kg_s != 0 && diag.added_damping_kg_s <= 0;

  const Vec3 qdd = b_m * n_m + b_b * n_b;  // (14)
  detail::limit_torque(params, state, inverse_dynamics(f.dyn, qdd, base_ddx_m_s2), qdd, command, diag);
}

void compute_command(Law law, const model::ModelParams& params, const LawParams& gains, const model::RobotState& state,
                     double base_ddx_m_s2, const TaskReference& ref, LawOutput& out) {
  out.mode = law_mode(law);
  out.tau.setZero();
  out.dq_ref.setZero();
  out.qdd_ref.setZero();
  TorqueCommand torque;
  switch (law) {
    case Law::Pivs:
      pivs_torque(params, gains.pivs, state, base_ddx_m_s2, ref, torque, out.diag);
      break;
    case Law::Pinv: {
      PivsGains pinv = gains.pivs;
      pinv.b_b = 0;
      pivs_torque(params, pinv, state, base_ddx_m_s2, ref, torque, out.diag);
      break;
    }
    case Law::Scvs:
      scvs_torque(params, gains.pivs, gains.scvs, state, base_ddx_m_s2, ref, torque, out.diag);
      break;
    case Law::PivsSr:
      pivs_sr_torque(params, gains.pivs, gains.pivs_sr, gains.friction, state, base_ddx_m_s2, ref, torque, out.diag);
      break;
    case Law::PivsVelocity:
    case Law::PinvVelocity: {
      VelocityLawGains velocity = gains.velocity;
      velocity.b_b = law_b_b(law, gains);
      RateCommand rate;
      pivs_velocity(params, velocity, state, ref, rate, out.diag);
      if (!std::isfinite(base_ddx_m_s2)) {
        out.diag.nonfinite_guard = true;
        rate.dq_ref.setZero();
      }
      out.dq_ref = rate.dq_ref;
      return;
    }
  }
  out.tau = torque.tau;
  out.qdd_ref = torque.qdd_ref;
}

}  // namespace trep::controller
