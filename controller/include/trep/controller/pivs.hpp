#pragma once
// Resolved-acceleration PIVS (Hara et al., eqs. 21-24) at torque level:
//   v'_ref  = v'_d + K_v (v_d - v) + K_p (x_d - x)                      (21)
//   q''_ref = J+ (v'_ref - J' q') + b_b n_bd x_b'                       (22)
//   tau     = H_m q''_ref + c_m + H_bm^T x_b''                          (23, 24)
// with n_bd = J_y x J_x (model.md's sign). b_b = 0 is plain pseudoinverse control ("pinv").
// Pure function of (model, gains, state, measured base acceleration, reference): no allocation,
// no I/O; real-time safe.
#include <string>

#include "trep/model/model.hpp"

namespace trep::controller {

using model::Mat23;
using model::Vec2;
using model::Vec3;

// The control laws of this project (laws.hpp has the new ones and the dispatch compute_command).
enum class Law { Pivs, Pinv, PivsVelocity, PinvVelocity, Scvs, PivsSr };

// "pivs", "pinv", "pivs_velocity", "pinv_velocity", "scvs" or "pivs_sr"; throws std::invalid_argument naming the
// unknown law and all known ones.
Law parse_law(const std::string& name);
const char* law_name(Law law);
// The laws whose command feeds forward a friction model (trep_controller --friction): pivs_sr.
bool uses_friction_model(Law law);

using model::TaskReference;

// K_v, K_p, b_b of (21)-(24): the model file's `controller` section as it is.
using PivsGains = model::TaskGains;

struct TorqueCommand {
  Vec3 tau = Vec3::Zero();        // after saturation
  Vec3 qdd_ref = Vec3::Zero();
};

struct LawDiagnostics {
  Vec2 x = Vec2::Zero();          // inertial tip
  Vec2 v = Vec2::Zero();
  Vec2 tip_error = Vec2::Zero();  // x_d - x
  double det_jjt = 0;
  double det_jvs = 0;             // det [J_x; J_y; H_bm] (< 0 over the scenario)
  double sigma_min_m = 0;         // smallest singular value of J
  Vec3 null_space_dir = Vec3::Zero();
  double added_damping_kg_s = 0;  // base damper the law adds: b_b H_bm n_bd (SCVS: b_b det J_vs' G_b)
  double reactionless_kg_m_s = 0; // |H_bm q'|: the arm's share of the X momentum (0 = no base reaction)
  double dls_damping_m = 0;       // pivs_sr's DLS damping lambda on the feedback (0 = off)
  double null_damping_1_s = 0;    // pivs_sr's null-space damping k_n this cycle
  bool torque_saturated = false;
  bool rate_saturated = false;
  bool nonfinite_guard = false;   // non-finite input or result: safe command substituted
  bool damping_nonpositive = false;
  bool singular_guard = false;    // sigma_min(J) below the guard: J+ regularized
  bool scvs_switched = false;     // SCVS near det J_vs = 0: b_m, b_b are the constants
};

// x_b'' is the base acceleration measured at the start of the period (model.md). Guards: non-finite
// inputs or result give model::safe_stop_torque and nonfinite_guard; sigma_min(J) < kSingularGuardSigma_m
// regularizes J+ (singular_guard); the torque is clipped at limits.tau_nm (torque_saturated).
void pivs_torque(const model::ModelParams& params, const PivsGains& gains, const model::RobotState& state,
                 double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag);

}  // namespace trep::controller
