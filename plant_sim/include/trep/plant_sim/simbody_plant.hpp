#pragma once
// TREP-R plant simulated with Simbody (shared/docs/model.md): a slider cart on a spring along
// inertial X carrying a 3-pin planar arm, no gravity. Coordinates map one to one onto the model
// library's z = [x_b, q1, q2, q3]. Torques are held constant over each step (ZOH); velocity-mode
// steps run the joint rate servo below at its own sample rate.
// Simbody stays behind the pimpl: its headers must be compiled without NDEBUG.
#include <cstdint>
#include <memory>

#include "trep/model/model.hpp"

namespace trep::plant_sim {

// The joint velocity servo a velocity-mode command runs on (the drive of a velocity-servoed robot,
// as the paper's real TREP-R): a digital PI on each joint rate, sampled at gains.rate_hz, its
// torque held until the next sample (ZOH) and clipped at tau_limit_nm; conditional-integration
// anti-windup (no integration while clipped in the error's direction). Shared by SimbodyPlant
// and the tests' analytic plant. No allocation.
class JointRateServo {
 public:
  JointRateServo() = default;
  JointRateServo(const model::VelocityServoGains& gains, const model::Vec3& tau_limit_nm);
  void reset() { integral_rad_.setZero(); }
  // Servo samples in one control period dt_s; throws std::invalid_argument unless gains.rate_hz * dt_s
  // is a positive integer (to 1e-9).
  int samples_per_period(double dt_s) const;
  // Torque for the next sample interval h_s from the reference and the sampled joint rate.
  model::Vec3 update(const model::Vec3& dq_ref_rad_s, const model::Vec3& dq_rad_s, double h_s);
  bool last_limited() const { return last_limited_; }
  const model::VelocityServoGains& gains() const { return gains_; }

 private:
  model::VelocityServoGains gains_;
  model::Vec3 tau_limit_nm_ = model::Vec3::Zero();
  model::Vec3 integral_rad_ = model::Vec3::Zero();  // integral of the rate error
  bool last_limited_ = false;
};

struct PlantOptions {
  double integrator_accuracy = 1e-8;  // relative local error of the Runge-Kutta-Merson integrator
  bool joint_friction = true;         // D_m on the pins
  bool base_damping = true;           // D_b on the slider (the spring K_b is always there)
  bool torque_limits = true;          // clip commands (and the velocity servo) to params.limits.tau_nm
  bool lock_joints = false;           // pins locked at the reset posture (rigid arm; q' forced to 0)
  model::VelocityServoGains velocity_servo;  // model file's velocity_servo; rate_hz = 0: no velocity mode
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
  // drive the joints, sampling q' at its own rate; integrates exactly to time_s() + dt_s. Returns the
  // servo torque averaged over the period (what a drive reports as applied). last_torque_limited()
  // tells whether any sample clipped. The servo's integral persists over consecutive velocity
  // steps; reset() and a torque step() clear it. Throws std::invalid_argument on non-finite dq_ref,
  // dt_s <= 0, or no servo rate configured / dt_s not a whole number of servo samples.
  model::Vec3 step_velocity(const model::Vec3& dq_ref_rad_s, double dt_s);

  // The integrator's work since the last reset(), for benchmarks and tests.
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
