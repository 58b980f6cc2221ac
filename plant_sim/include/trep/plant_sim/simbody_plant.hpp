#pragma once
// TREP-R plant simulated with Simbody (shared/docs/model.md): a slider cart on a spring along
// inertial X carrying a 3-pin planar arm, no gravity. Coordinates map one to one onto the model
// library's z = [x_b, q1, q2, q3]. Torques are held constant over each step (ZOH); in velocity-mode
// steps the joint rate servo below is a force element integrated with the arm.
// Simbody stays behind the pimpl: its headers must be compiled without NDEBUG.
#include <cstdint>
#include <memory>

#include "trep/model/model.hpp"

namespace trep::plant_sim {

// The joint velocity servo a velocity-mode command runs on (the drive of a velocity-servoed robot,
// as the paper's real TREP-R): a continuous-time PI on each joint rate,
//   tau = clip(kp (q'_ref - q') + ki I),   I' = q'_ref - q',
// clipped at tau_limit_nm. Anti-windup at control-period granularity (conditional integration): a
// joint whose torque was clipped during the period in the direction its rate error pushes keeps the
// integral it started the period with; otherwise I advances by the period's integral of the error.
// This class holds the law and I between periods; the integration within a period is the plant's
// (SimbodyPlant: a force element inside Simbody's integrator; the tests' analytic plant: its own
// RK4). No allocation.
class JointRateServo {
 public:
  JointRateServo() = default;
  JointRateServo(const model::VelocityServoGains& gains, const model::Vec3& tau_limit_nm);
  bool configured() const { return gains_.configured(); }
  void reset() { integral_rad_.setZero(); }

  // PI output before clipping, for the rate error and its integral I.
  model::Vec3 unclipped_torque(const model::Vec3& error_rad_s, const model::Vec3& integral_rad) const {
    return gains_.kp_n_m_s_rad.cwiseProduct(error_rad_s) + gains_.ki_n_m_rad.cwiseProduct(integral_rad);
  }
  model::Vec3 clip(const model::Vec3& tau_nm) const { return tau_nm.cwiseMax(-tau_limit_nm_).cwiseMin(tau_limit_nm_); }

  // I at the start of the current period.
  const model::Vec3& integral_rad() const { return integral_rad_; }
  // Closes a period from the integrals over it of the rate error and of (unclipped - applied)
  // torque (exactly zero for a joint that was never clipped); applies the anti-windup rule.
  void end_period(const model::Vec3& error_integral_rad, const model::Vec3& clipped_excess_n_m_s);
  // Whether any joint was clipped in the last period.
  bool last_limited() const { return last_limited_; }
  const model::VelocityServoGains& gains() const { return gains_; }

 private:
  model::VelocityServoGains gains_;
  model::Vec3 tau_limit_nm_ = model::Vec3::Zero();
  model::Vec3 integral_rad_ = model::Vec3::Zero();  // integral of the rate error
  bool last_limited_ = false;
};

struct PlantOptions {
  double integrator_accuracy = 1e-8;  // relative local error of the torque-mode Runge-Kutta-Merson integrator
  bool joint_friction = true;         // D_m on the pins
  bool base_damping = true;           // D_b on the slider (the spring K_b is always there)
  bool torque_limits = true;          // clip commands (and the velocity servo) to params.limits.tau_nm
  bool lock_joints = false;           // pins locked at the reset posture (rigid arm; q' forced to 0)
  model::VelocityServoGains velocity_servo;  // model file's velocity_servo; zero gains: no velocity mode
  // Velocity mode runs on its own Runge-Kutta-Merson integrator: the servo acts within ~1 ms and its
  // fastest coupled mode (~1e4 1/s) bounds any explicit step, so the step cap dt / min_steps is what
  // resolves it, and the tolerance is the safety net at clipping kinks. Measured on the scenario:
  // 3.7 steps (20 realizations) per period, within 1.4e-9 rad and 7.5e-6 rad/s of a 1e-11 run.
  double servo_integrator_accuracy = 1e-4;
  int servo_min_steps_per_period = 3;
};

class SimbodyPlant {
 public:
  SimbodyPlant(const model::ModelParams& params, const PlantOptions& options);
  ~SimbodyPlant();
  SimbodyPlant(const SimbodyPlant&) = delete;
  SimbodyPlant& operator=(const SimbodyPlant&) = delete;

  // Sets the state and time and holds zero torque. With lock_joints, initial.dq is ignored.
  void reset(const model::RobotState& initial, double t0_s = 0.0);
  double time_s() const;
  model::RobotState state() const;

  // x_b'' now under the torque currently held (t_k^-: the previous period's torque; zero after
  // reset), i.e. what an accelerometer on the base samples at the period boundary.
  double base_acceleration_m_s2() const;
  model::Vec4 generalized_acceleration() const;  // [x_b'', q''] under the held torque

  // Clips tau (if enabled), holds it and integrates exactly to time_s() + dt_s.
  // Returns the applied torque.
  model::Vec3 step(const model::Vec3& tau_nm, double dt_s);
  bool last_torque_limited() const;

  // Velocity mode: holds dq_ref over dt_s and lets the joint rate servo (options.velocity_servo)
  // drive the joints, evaluated continuously inside the integration; integrates exactly to
  // time_s() + dt_s. Returns the servo torque averaged over the period (what a drive reports as
  // applied). last_torque_limited() tells whether any joint's torque clipped during the period. The
  // servo's integral persists over consecutive velocity steps; reset() and a torque step() clear it.
  // Throws std::invalid_argument on non-finite dq_ref, dt_s <= 0, or no servo configured.
  model::Vec3 step_velocity(const model::Vec3& dq_ref_rad_s, double dt_s);

  // The integrators' work in steps since construction (both modes), for benchmarks and tests.
  struct IntegratorCounts {
    std::int64_t steps_taken = 0;
    std::int64_t steps_attempted = 0;
    std::int64_t realizations = 0;
  };
  IntegratorCounts integrator_counts() const;

  // Simbody's own computations at the current state, to cross-check the analytic model.
  model::Mat4 mass_matrix() const;   // order [x_b, q1, q2, q3]
  model::Vec4 coriolis() const;      // c(z, z'): inverse dynamics with z'' = 0 and no applied forces
  model::Vec2 tip_position() const;  // end of link 3 in W (X, Y)
  double mechanical_energy() const;  // kinetic + spring potential

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::plant_sim
