#pragma once
// The control-law family of issue 4 next to the paper's PIVS (pivs.hpp), and one dispatch entry
// point. Notation of shared/docs/paper.md; n_bd = J_y x J_x (model.md's sign), J+ = J^T (J J^T)^-1.
//
//   pivs, pinv     resolved acceleration, paper (21)-(24) (pinv: b_b = 0)            -> torque
//   pivs_velocity  resolved velocity, paper (25)-(26)                                  -> joint rate
//   pinv_velocity  the same with b_b = 0 (plain pseudoinverse rate control)            -> joint rate
//   scvs           singularity-consistent vibration suppression, paper (12)-(16)       -> torque
//   pivs_sr        PIVS + null-space damping + friction feed-forward (with a friction
//                  model) or feedback-only damped least squares (without one), issue 4 -> torque
//
// Every function here is pure: fixed-size Eigen, no allocation, no I/O, no exceptions; real-time
// safe. Guards common to all laws: non-finite inputs (state, reference, x_b'') or a non-finite
// result give the safe command (model::safe_stop_torque, or zero rate) and nonfinite_guard; sigma_min(J) below
// kSingularGuardSigma_m regularizes J+ (singular_guard); torques clip at limits.tau_nm
// (torque_saturated), joint rates scale down to limits.dq_rad_s (rate_saturated).
#include "trep/controller/pivs.hpp"
#include "trep/model/model.hpp"

namespace trep::controller {

using model::PivsSrGains;
using model::ScvsGains;
using model::VelocityLawGains;

// Below this sigma_min(J) every law uses J^T (J J^T + l^2 I)^-1, l^2 = s^2 (1 - (sigma_min / s)^2),
// s = kSingularGuardSigma_m, instead of J+: finite at an exact singularity, continuous at s. Far
// below the scenarios' sigma_min (0.022 m; 0.0185 m on the near-singular variant).
constexpr double kSingularGuardSigma_m = 1e-3;

// Joint friction model for pivs_sr's feed-forward tau_ff = viscous .* q' (the plant's friction is
// tau_f = -D_m q'). An identified model, never the plant's own config: valid = false means none.
struct FrictionModel {
  bool valid = false;
  Vec3 viscous_n_m_s_rad = Vec3::Zero();
};

// When pivs_sr applies feedback-only DLS.
enum class DlsUse { Never, WithoutFrictionModel, Always };

struct PivsSrParams {
  PivsSrGains gains;
  DlsUse dls = DlsUse::WithoutFrictionModel;
};

// Everything any law needs besides the model; law_params() fills it from the model file.
struct LawParams {
  PivsGains pivs;             // K_v, K_p, b_b of (21)-(24); also pivs_sr's, and scvs's K_v, K_p
  VelocityLawGains velocity;  // K_p [1/s], b_b of (25)-(26)
  ScvsGains scvs;
  PivsSrParams pivs_sr;
  FrictionModel friction;  // pivs_sr only; the paper's laws never compensate friction
};

// The model file's gains; friction left invalid (it is identified, not read from the plant).
LawParams law_params(const model::TrepModel& model);

using model::CommandMode;

struct LawOutput {
  CommandMode mode = CommandMode::Torque;
  Vec3 tau = Vec3::Zero();      // torque mode: after saturation; velocity mode: zero
  Vec3 dq_ref = Vec3::Zero();   // velocity mode: after saturation; torque mode: zero
  Vec3 qdd_ref = Vec3::Zero();  // torque mode: the law's joint acceleration; velocity mode: zero
  LawDiagnostics diag;
};

struct RateCommand {
  Vec3 dq_ref = Vec3::Zero();  // after saturation
};

// Resolved-velocity PIVS, paper (25)-(26) with model.md's velocity-law section:
//   v_ref   = v_d + K_p (x_d - x)                    x, v inertial (x_b included)      (25)
//   q'_ref  = J+ v_ref + b_b n_bd x_b                x_b = measured base deflection    (26)
// b_b n_bd x_b adds the base damper b_b H_bm n_bd through the joint velocity servo (the plant's
// JointRateServo in simulation; paper Fig. 4 on the real robot). The rate
// scales down uniformly (direction kept) to limits.dq_rad_s. Guards as above; fallback zero rate.
void pivs_velocity(const model::ModelParams& params, const VelocityLawGains& gains, const model::RobotState& state,
                   const TaskReference& ref, RateCommand& command, LawDiagnostics& diag);

// SCVS at the acceleration level, paper (12)-(16) (the singularity-consistent method of Nenchev,
// i.e. Kanamiya, and co-workers, which the paper builds on), with the rows of J_vs ordered J_vs' = [J_y; J_x; H_bm] so
// that D = det J_vs' = H_bm n_bd = -det J_vs > 0 over the scenario (model.md):
//   v'_ref of (21) = q''*_d t* (t* unit: the commanded tip acceleration's direction, q''*_d its size)
//   n_m     = adj(J_vs') [t*; 0]                 reactionless: H_bm n_m = 0, J n_m = D t*
//   n_b     = adj(J_vs') [-a; G_b x_b'], a = J' q' (the q'* t*' part of the paper's a is in v'_ref)
//   q''     = b_m n_m + b_b n_b                                                       (14)
//   |D| >= det_switch: b_m = q''*_d / D, b_b = 1 / D   (15)-(16): then exactly J q'' = v'_ref - J'q'
//                      and H_bm q'' = G_b x_b' (constraint (3))
//   |D| <  det_switch: b_m = b_m_near q''*_d, b_b = b_b_near (positive constants; the tip
//                      acceleration along t* becomes b_m D: it slows, and reverses past D = 0)
//   tau     = H_m q'' + c_m + H_bm^T x_b''                                           (23)
void scvs_torque(const model::ModelParams& params, const PivsGains& task, const ScvsGains& gains,
                 const model::RobotState& state, double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command,
                 LawDiagnostics& diag);

// Singularity-robust PIVS (issue 4's answer to the paper's open problem):
//   a_ff = v'_d - J' q',   a_fb = K_v (v_d - v) + K_p (x_d - x)                       (21) split
//   q''  = J+ a_ff + J#_fb a_fb + b_b n_bd x_b' - k_n ((I - J+ J) q' - r_n)           (22) + damping
//   tau  = H_m q'' + c_m + H_bm^T x_b'' + D^_m q'                                     (23) + friction ff
// - Null-space damping of the self-motion, -k_n (I - J+ J) q' (Hsu, Hauser & Sastry, "Dynamic
//   control of redundant manipulators", 1989): the friction feed-forward removes the only damping
//   PIVS's self-motion had. With damp_toward_vibration_rate, r_n = b_b n_bd x_b (the velocity-level
//   vibration term of paper (26)) instead of 0, so a stiff k_n keeps the base damping.
// - Friction feed-forward D^_m q' from an identified viscous model (FrictionModel; none: skipped).
// - J#_fb = J+, or feedback-only damped least squares J^T (J J^T + lambda^2 I)^-1 (Nakamura &
//   Hanafusa 1986; Wampler 1986) with lambda^2 = lambda_max^2 (1 - (sigma_min / sigma_threshold)^2)
//   below the threshold, else 0 (Chiaverini 1997 schedules on sigma_min); used per PivsSrParams::dls
//   (default: only without a friction model).
// The vibration term and the damping lie exactly in the null space of J (J n_bd = 0, J (I - J+ J) = 0;
// under the singular guard J+ is regularized and the projector only nearly exact).
// With k_n = 0, no (or a zero) friction model and DLS off, or on with sigma_min above its
// threshold, it is pivs_torque.
void pivs_sr_torque(const model::ModelParams& params, const PivsGains& gains, const PivsSrParams& sr,
                    const FrictionModel& friction, const model::RobotState& state, double base_ddx_m_s2,
                    const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag);

// The one entry point: runs `law` and fills `out` (mode, command, diagnostics). pinv is pivs with
// b_b = 0. Any non-finite input, x_b'' included (the velocity law does not use it, but a broken
// sensor stops the arm), gives the law's safe command and nonfinite_guard.
void compute_command(Law law, const model::ModelParams& params, const LawParams& gains, const model::RobotState& state,
                     double base_ddx_m_s2, const TaskReference& ref, LawOutput& out);

CommandMode law_mode(Law law);
// The vibration gain b_b `law` runs with: 0 for pinv and pinv_velocity, the velocity law's for
// pivs_velocity, the torque law's (controller.b_b) for the others.
double law_b_b(Law law, const LawParams& params);

}  // namespace trep::controller
