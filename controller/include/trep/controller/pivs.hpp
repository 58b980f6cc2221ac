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

enum class Law { Pivs, Pinv };

// "pivs" or "pinv"; throws std::invalid_argument naming the unknown law and the known ones.
Law parse_law(const std::string& name);
const char* law_name(Law law);
// b_b used by `law`: the model's for pivs, 0 for pinv.
double law_b_b(Law law, const model::TaskGains& gains);

struct TaskReference {
  Vec2 x_d = Vec2::Zero();
  Vec2 v_d = Vec2::Zero();
  Vec2 a_d = Vec2::Zero();
};

struct PivsGains {
  double K_v = 0;
  double K_p = 0;
  double b_b = 0;
};

struct TorqueCommand {
  Vec3 tau = Vec3::Zero();        // after saturation
  Vec3 qdd_ref = Vec3::Zero();
};

struct LawDiagnostics {
  Vec2 x = Vec2::Zero();          // inertial tip
  Vec2 v = Vec2::Zero();
  Vec2 tip_error = Vec2::Zero();  // x_d - x
  double det_jjt = 0;
  double det_jvs = 0;
  Vec3 null_space_dir = Vec3::Zero();
  double added_damping_kg_s = 0;  // b_b H_bm n_bd
  bool torque_saturated = false;
  bool nonfinite_guard = false;
  bool damping_nonpositive = false;
};

// x_b'' is the base acceleration measured at the start of the period (model.md).
void pivs_torque(const model::ModelParams& params, const PivsGains& gains, const model::RobotState& state,
                 double base_ddx_m_s2, const TaskReference& ref, TorqueCommand& command, LawDiagnostics& diag);

// The command a guard substitutes when inputs or results are not finite: joint damping toward
// rest (gravity-free model, so no holding torque is needed), within the torque limits.
Vec3 safe_torque(const model::ModelParams& params, const Vec3& dq);

}  // namespace trep::controller
