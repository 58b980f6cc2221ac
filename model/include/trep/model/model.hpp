#pragma once
// TREP-R: a 3-joint planar arm on a cart that deflects along inertial X (shared/docs/model.md).
// Generalized coordinates z = [x_b, q1, q2, q3]; EOM paper (1):
//   [H_b H_bm; H_bm^T H_m] [x_b''; q''] + [c_b; c_m] + diag(D_b, D_m) z' + [K_b x_b; 0] = [0; tau].
// Everything here is a pure function on fixed-size Eigen types: no allocation, no I/O.
#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace trep::model {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using RowVec3 = Eigen::RowVector3d;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

// One rigid link, folded from its bar and distal point mass.
struct LinkParams {
  double length_m = 0;
  double mass_kg = 0;
  double com_m = 0;              // CoM distance from the proximal joint along the link axis
  double inertia_kg_m2 = 0;      // planar inertia about the CoM
};

struct Limits {
  Vec3 tau_nm = Vec3::Zero();
  Vec3 dq_rad_s = Vec3::Zero();
  Vec3 q_min_rad = Vec3::Zero();
  Vec3 q_max_rad = Vec3::Zero();
};

struct ModelParams {
  std::array<LinkParams, 3> links;
  double cart_mass_kg = 0;
  double base_stiffness_n_m = 0;
  double base_damping_n_s_m = 0;
  Vec3 joint_friction_n_m_s = Vec3::Zero();
  Limits limits;

  double arm_mass_kg() const { return links[0].mass_kg + links[1].mass_kg + links[2].mass_kg; }
  double total_mass_kg() const { return cart_mass_kg + arm_mass_kg(); }  // H_b
  double reach_m() const { return links[0].length_m + links[1].length_m + links[2].length_m; }
};

// The tip's desired position, velocity and acceleration in the inertial frame: what the
// trajectory evaluates and the control laws track.
struct TaskReference {
  Vec2 x_d = Vec2::Zero();
  Vec2 v_d = Vec2::Zero();
  Vec2 a_d = Vec2::Zero();
};

// What a joint command holds: torques, or joint rates for the drives' rate servo.
enum class CommandMode { Torque, Velocity };

// Robot state in generalized coordinates.
struct RobotState {
  double base_x_m = 0;
  double base_dx_m_s = 0;
  Vec3 q = Vec3::Zero();
  Vec3 dq = Vec3::Zero();
};

// Largest |x_b| a start state may hold: the base spring's modelled range (the bridge stops at 8 mm).
inline constexpr double kMaxBaseDeflectionM = 0.05;

struct CircleScenario {
  double radius_m = 0;
  double duration_s = 0;
  double hold_s = 0;
  double farthest_at_s = 0;
  double near_singular_radius_m = 0;
};

struct TaskGains {
  double K_v = 0;   // [1/s]
  double K_p = 0;   // [1/s^2]
  double b_b = 0;   // [1/(m^3 s)]
};

// Resolved-velocity PIVS, paper (25)-(26): q'_ref = J+ (v_d + K_p (x_d - x)) + b_b n_bd x_b.
struct VelocityLawGains {
  double K_p = 0;   // [1/s] (the torque law's K_p is [1/s^2]; model.md's velocity section)
  double b_b = 0;   // [1/(m^3 s)], same sign convention as TaskGains::b_b
};

// The plant's joint velocity servo for velocity-mode commands: a continuous-time PI on joint rate,
// clipped at limits.tau_nm (plant_sim::JointRateServo). Zero gains: no servo.
struct VelocityServoGains {
  Vec3 kp_n_m_s_rad = Vec3::Zero();
  Vec3 ki_n_m_rad = Vec3::Zero();
  bool configured() const { return (kp_n_m_s_rad.array() > 0).all(); }
};

// SCVS at the acceleration level, paper (12)-(16), in the project's row order J_vs' = [J_y; J_x; H_bm]
// whose determinant H_bm n_bd is > 0 over the scenario (model.md), so "positive constants" fit.
struct ScvsGains {
  double G_b_kg_s = 0;            // active damper gain of constraint (3): H_bm q'' = G_b x_b'
  double det_switch_kg_m3 = 0;    // |det J_vs| below which b_m, b_b switch to the constants
  double b_m_near_1_kg_m3 = 0;    // b_m per unit commanded tip acceleration near the singularity
  double b_b_near_1_kg_m3 = 0;    // b_b near the singularity
};

// Singularity-robust PIVS (issue 4): null-space joint damping and, without a friction model,
// feedback-only damped least squares scheduled on sigma_min(J).
struct PivsSrGains {
  double k_n_1_s = 0;                 // null-space damping -k_n (I - J+ J) q'
  // The damping acts on P q' - b_b n_bd x_b (the self-motion relative to paper (26)'s velocity-level
  // vibration term) instead of P q': a stiff damping then keeps the base damping of (26).
  bool damp_toward_vibration_rate = false;
  double dls_sigma_threshold_m = 0;   // DLS damping is zero above this sigma_min(J)
  double dls_lambda_max_m = 0;        // DLS damping at sigma_min = 0
};

// Everything the model file holds.
struct TrepModel {
  ModelParams params;
  RobotState initial_state;
  CircleScenario circle;
  TaskGains gains;
  VelocityLawGains velocity_gains;
  VelocityServoGains velocity_servo;
  ScvsGains scvs;
  PivsSrGains pivs_sr;
  double control_period_s = 0;

  // Control periods in the scenario: the circle and its hold.
  std::uint64_t scenario_periods() const {
    return static_cast<std::uint64_t>(std::llround((circle.duration_s + circle.hold_s) / control_period_s));
  }
};

// Folds a uniform bar plus a distal point mass into one rigid link (model.md formulas).
LinkParams fold_link(double length_m, double bar_mass_kg, double end_mass_kg);

// Reads and validates the model YAML; throws config::ConfigError naming the key.
TrepModel load_model(const std::string& path);

// Tip kinematics in the inertial frame W.
struct TipKinematics {
  Vec2 p_WE = Vec2::Zero();        // tip position (includes x_b)
  Mat23 J = Mat23::Zero();         // d p_WE / dq
  Vec2 Jdot_dq = Vec2::Zero();     // J' q'
};

Vec3 absolute_angles(const Vec3& q);
Vec2 tip_position(const ModelParams& p, double base_x_m, const Vec3& q);
// The joints and the tip in the inertial frame: [0] joint 1 on the cart (x_b, 0), [1] joint 2,
// [2] joint 3, [3] the tip (= tip_position). Link j runs from [j] to [j+1] at absolute_angles(q)[j].
std::array<Vec2, 4> joint_positions(const ModelParams& p, double base_x_m, const Vec3& q);
Mat23 tip_jacobian(const ModelParams& p, const Vec3& q);
void compute_tip_kinematics(const ModelParams& p, const RobotState& s, TipKinematics& out);
// Inertial tip velocity [x_b', 0] + J q'.
Vec2 tip_velocity(const TipKinematics& k, const RobotState& s);

// Arm rows and base row of the EOM.
struct Dynamics {
  double H_b = 0;
  RowVec3 H_bm = RowVec3::Zero();
  Mat3 H_m = Mat3::Zero();
  Vec3 c_m = Vec3::Zero();
  double c_b = 0;
};

void compute_dynamics(const ModelParams& p, const Vec3& q, const Vec3& dq, Dynamics& out);
// Full 4x4 mass matrix in the order [x_b, q1, q2, q3].
Mat4 mass_matrix(const ModelParams& p, const Vec3& q);
// System centre of mass (cart + links) in W.
Vec2 com_position(const ModelParams& p, double base_x_m, const Vec3& q);
// Kinetic + spring energy.
double mechanical_energy(const ModelParams& p, const RobotState& s);

// Null-space vector of J with the project sign (model.md): n_bd = J_y x J_x, so J n_bd = 0 and
// H_bm n_bd = -det([J; H_bm]) (> 0 over the scenario).
Vec3 null_space_direction(const Mat23& J);
// det J_vs with J_vs = [J; H_bm] (rows J_x, J_y, H_bm).
double det_jvs(const Mat23& J, const RowVec3& H_bm);

// Joint damping of the torque-mode safe stop [N m s/rad]: what a guard or a watchdog applies.
constexpr double kSafeStopDamping_n_m_s_rad = 0.5;
// The torque-mode safe stop: joint damping toward rest within the torque limits (gravity-free
// model, so no holding torque is needed); zero for a non-finite rate.
Vec3 safe_stop_torque(const ModelParams& p, const Vec3& dq);

}  // namespace trep::model
