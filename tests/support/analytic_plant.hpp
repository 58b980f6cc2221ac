#pragma once
// A second, independent plant for controller tests without DDS or Simbody: the analytic EOM of
// the model library integrated with RK4, torque held over each control period; or, in velocity
// mode, the plant library's continuous joint rate servo law (JointRateServo) integrated with the
// arm by fine fixed-step RK4, its integral an ODE state (SimbodyPlant uses a closed form instead).
#include <Eigen/Cholesky>

#include <limits>

#include "trep/model/model.hpp"
#include "trep/plant_sim/simbody_plant.hpp"

namespace trep::test_support {

struct AnalyticPlant {
  model::ModelParams params;
  bool joint_friction = true;
  model::RobotState state;
  model::Vec3 tau_held = model::Vec3::Zero();
  plant_sim::JointRateServo servo;  // velocity mode; set_velocity_servo() configures it
  // RK4 steps per velocity-mode period: h = 20 us puts the servo's fastest mode (~1.2e4 1/s) at h lambda 0.24.
  int velocity_substeps = 50;

  // z'' = M^-1 ([0; tau] - c - D z' - [K_b x_b; 0]).
  model::Vec4 acceleration(const model::RobotState& s) const { return acceleration(s, tau_held); }
  model::Vec4 acceleration(const model::RobotState& s, const model::Vec3& tau) const {
    model::Dynamics d;
    model::compute_dynamics(params, s.q, s.dq, d);
    model::Vec4 rhs;
    rhs[0] = -d.c_b - params.base_damping_n_s_m * s.base_dx_m_s - params.base_stiffness_n_m * s.base_x_m;
    rhs.tail<3>() = tau - d.c_m;
    if (joint_friction) rhs.tail<3>() -= params.joint_friction_n_m_s.cwiseProduct(s.dq);
    return model::mass_matrix(params, s.q).llt().solve(rhs);
  }
  double base_acceleration() const { return acceleration(state)[0]; }

  // Velocity mode: servo clipped at params.limits.tau_nm unless servo_torque_limits is false.
  void set_velocity_servo(const model::VelocityServoGains& gains, bool servo_torque_limits = true) {
    const double no_limit = std::numeric_limits<double>::infinity();
    servo = plant_sim::JointRateServo(gains,
                                      servo_torque_limits ? params.limits.tau_nm : model::Vec3::Constant(no_limit));
  }

  // Velocity mode: RK4 on [state, I, integral of tau, integral of (unclipped - applied) tau] with
  // I' = dq_ref - dq; the servo's anti-windup closes the period. Returns the torque averaged over dt.
  model::Vec3 step_velocity(const model::Vec3& dq_ref, double dt) {
    struct Servoed {
      model::RobotState s;
      model::Vec3 integral = model::Vec3::Zero(), tau_integral = model::Vec3::Zero(), excess = model::Vec3::Zero();
    };
    auto torques = [&](const Servoed& x, model::Vec3& unclipped, model::Vec3& tau) {
      unclipped = servo.unclipped_torque(dq_ref - x.s.dq, x.integral);
      tau = servo.clip(unclipped);
    };
    auto deriv = [&](const Servoed& x) {
      model::Vec3 unclipped, tau;
      torques(x, unclipped, tau);
      const model::Vec4 a = acceleration(x.s, tau);
      Servoed d;
      d.s.base_x_m = x.s.base_dx_m_s;
      d.s.q = x.s.dq;
      d.s.base_dx_m_s = a[0];
      d.s.dq = a.tail<3>();
      d.integral = dq_ref - x.s.dq;
      d.tau_integral = tau;
      d.excess = unclipped - tau;
      return d;
    };
    auto add = [](const Servoed& x, const Servoed& d, double f) {
      Servoed r;
      r.s.base_x_m = x.s.base_x_m + f * d.s.base_x_m;
      r.s.base_dx_m_s = x.s.base_dx_m_s + f * d.s.base_dx_m_s;
      r.s.q = x.s.q + f * d.s.q;
      r.s.dq = x.s.dq + f * d.s.dq;
      r.integral = x.integral + f * d.integral;
      r.tau_integral = x.tau_integral + f * d.tau_integral;
      r.excess = x.excess + f * d.excess;
      return r;
    };
    Servoed x;
    x.s = state;
    x.integral = servo.integral_rad();
    const double h = dt / velocity_substeps;
    for (int i = 0; i < velocity_substeps; ++i) {
      const Servoed k1 = deriv(x);
      const Servoed k2 = deriv(add(x, k1, h / 2));
      const Servoed k3 = deriv(add(x, k2, h / 2));
      const Servoed k4 = deriv(add(x, k3, h));
      Servoed sum = add(add(add(k1, k2, 2), k3, 2), k4, 1);  // k1 + 2 k2 + 2 k3 + k4
      x = add(x, sum, h / 6);
    }
    state = x.s;
    model::Vec3 unclipped;
    torques(x, unclipped, tau_held);  // the torque at the period's end: what base_acceleration() sees
    servo.end_period(x.integral - servo.integral_rad(), x.excess);
    return x.tau_integral / dt;
  }

  void step(const model::Vec3& tau, double dt, int substeps = 10) {
    servo.reset();
    integrate(tau, dt, substeps);
  }

  void integrate(const model::Vec3& tau, double dt, int substeps) {
    tau_held = tau;
    const double h = dt / substeps;
    for (int i = 0; i < substeps; ++i) {
      auto deriv = [&](const model::RobotState& s, model::RobotState& ds) {
        const model::Vec4 a = acceleration(s);
        ds.base_x_m = s.base_dx_m_s;
        ds.q = s.dq;
        ds.base_dx_m_s = a[0];
        ds.dq = a.tail<3>();
      };
      auto add = [](const model::RobotState& s, const model::RobotState& ds, double f) {
        model::RobotState r;
        r.base_x_m = s.base_x_m + f * ds.base_x_m;
        r.base_dx_m_s = s.base_dx_m_s + f * ds.base_dx_m_s;
        r.q = s.q + f * ds.q;
        r.dq = s.dq + f * ds.dq;
        return r;
      };
      model::RobotState k1, k2, k3, k4;
      deriv(state, k1);
      deriv(add(state, k1, h / 2), k2);
      deriv(add(state, k2, h / 2), k3);
      deriv(add(state, k3, h), k4);
      state.base_x_m += h / 6 * (k1.base_x_m + 2 * k2.base_x_m + 2 * k3.base_x_m + k4.base_x_m);
      state.base_dx_m_s += h / 6 * (k1.base_dx_m_s + 2 * k2.base_dx_m_s + 2 * k3.base_dx_m_s + k4.base_dx_m_s);
      state.q += h / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
      state.dq += h / 6 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
    }
  }
};

// Base energy: spring plus the system's kinetic energy of X motion at the base rate.
inline double base_energy(const model::ModelParams& p, const model::RobotState& s) {
  return 0.5 * p.base_stiffness_n_m * s.base_x_m * s.base_x_m + 0.5 * p.total_mass_kg() * s.base_dx_m_s * s.base_dx_m_s;
}

}  // namespace trep::test_support
