#pragma once
// TREP-R plant simulated with Simbody (shared/docs/model.md): a slider cart on a spring along
// inertial X carrying a 3-pin planar arm, no gravity. Coordinates map one to one onto the model
// library's z = [x_b, q1, q2, q3]. Torques are held constant over each step (ZOH).
// Simbody stays behind the pimpl: its headers must be compiled without NDEBUG.
#include <memory>

#include "trep/model/model.hpp"

namespace trep::plant_sim {

struct PlantOptions {
  double integrator_accuracy = 1e-8;  // relative local error of the Runge-Kutta-Merson integrator
  bool joint_friction = true;         // D_m on the pins
  bool base_damping = true;           // D_b on the slider (the spring K_b is always there)
  bool torque_limits = true;          // clip commands to params.limits.tau_nm
  bool lock_joints = false;           // pins locked at the reset posture (rigid arm; q' forced to 0)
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
