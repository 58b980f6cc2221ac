#include "trep/plant_sim/simbody_plant.hpp"

#include <Simbody.h>

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

// Debian's SimTKcommon is built without NDEBUG; with it, class layouts differ and realizeTopology crashes.
#ifdef NDEBUG
#error "compile Simbody translation units without NDEBUG"
#endif

namespace trep::plant_sim {
namespace {

constexpr int kNumMobilities = 4;
// The cart only translates and the links only turn about Z, so these inertias never enter the
// planar dynamics; they just have to form a valid rigid body.
constexpr double kCartInertiaKgM2 = 1e-2;
constexpr double kLinkAxialInertiaKgM2 = 1e-6;
// stepTo() normally lands on the boundary in one call; more means the integrator is stuck.
constexpr int kMaxStepCallsPerPeriod = 1000;
// A step cap of exactly dt / n can leave a sliver for an (n+1)-th step after rounding.
constexpr double kServoStepCapSlack = 1.002;

SimTK::Body::Rigid link_body(const model::LinkParams& link) {
  const SimTK::Vec3 com(link.com_m, 0, 0);
  const SimTK::Inertia central(SimTK::Vec3(kLinkAxialInertiaKgM2, link.inertia_kg_m2, link.inertia_kg_m2));
  // MassProperties wants the inertia about the body origin (the joint), which lies at -com from the CoM.
  return SimTK::Body::Rigid(SimTK::MassProperties(link.mass_kg, com, central.shiftFromMassCenter(-com, link.mass_kg)));
}

SimTK::Body::Rigid cart_body(double mass_kg) {
  return SimTK::Body::Rigid(SimTK::MassProperties(mass_kg, SimTK::Vec3(0), SimTK::Inertia(kCartInertiaKgM2)));
}

}  // namespace

JointRateServo::JointRateServo(const model::VelocityServoGains& gains, const model::Vec3& tau_limit_nm)
    : gains_(gains), tau_limit_nm_(tau_limit_nm) {}

void JointRateServo::end_period(const model::Vec3& error_integral_rad, const model::Vec3& clipped_excess_n_m_s) {
  last_limited_ = false;
  for (int i = 0; i < 3; ++i) {
    if (clipped_excess_n_m_s[i] != 0) {
      last_limited_ = true;
      // The excess has the sign of the limit hit: integrating an error of that sign winds up.
      if (clipped_excess_n_m_s[i] * error_integral_rad[i] > 0) continue;
    }
    integral_rad_[i] += error_integral_rad[i];
  }
}

namespace {

// The servo's parameters for the current period, held in the State: setting them invalidates
// Stage::Dynamics, so the forces are re-evaluated.
struct ServoPeriod {
  bool active = false;
  double t0_s = 0;
  double inv_dt_1_s = 0;  // the Z rates are scaled to period averages, so the error control sees N m
  model::Vec3 dq_ref_rad_s = model::Vec3::Zero();
  model::Vec3 integral0_rad = model::Vec3::Zero();  // I at t0_s
  model::Vec3 q0_rad = model::Vec3::Zero();         // joint angles at t0_s
};

// Z variables of the servo force, integrated with the arm over each period from 0 (divided by the
// period, so they end as period averages).
constexpr int kZTorque = 0;     // [3] average applied servo torque [N m]
constexpr int kZExcess = 3;     // [3] average (unclipped - applied) torque [N m]; exactly 0 unless clipped
constexpr int kNumServoZ = 6;

// The joint rate servo as a force element on the three pins: tau(t) = clip(kp e + ki I) with
// e = q'_ref - q' and I(t) = I_0 + q'_ref (t - t0) - (q - q0), exact for the period's constant
// q'_ref, so the integral needs no state of its own. Inactive (no force, zero Z rates) in torque mode.
class ServoForce : public SimTK::Force::Custom::Implementation {
 public:
  ServoForce(const SimTK::GeneralForceSubsystem& forces, const JointRateServo& servo) : forces_(forces), servo_(servo) {}

  void realizeTopology(SimTK::State& s) const override {
    const SimTK::SubsystemIndex subsystem = forces_.getMySubsystemIndex();
    z_ = s.allocateZ(subsystem, SimTK::Vector(kNumServoZ, 0.0));
    period_ = s.allocateDiscreteVariable(subsystem, SimTK::Stage::Dynamics, new SimTK::Value<ServoPeriod>());
  }

  void calcForce(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>&, SimTK::Vector_<SimTK::Vec3>&,
                 SimTK::Vector& mobility_forces) const override {
    SimTK::Vector& zdot = s.updZDot(forces_.getMySubsystemIndex());
    const ServoPeriod& p = period(s);
    if (!p.active) {
      for (int i = 0; i < kNumServoZ; ++i) zdot[z_ + i] = 0;
      return;
    }
    const SimTK::Vector& q = s.getQ();
    const SimTK::Vector& u = s.getU();
    const model::Vec3 q_rad(q[1], q[2], q[3]);
    const model::Vec3 error_rad_s = p.dq_ref_rad_s - model::Vec3(u[1], u[2], u[3]);
    const model::Vec3 integral_rad = p.integral0_rad + p.dq_ref_rad_s * (s.getTime() - p.t0_s) - (q_rad - p.q0_rad);
    const model::Vec3 unclipped_nm = servo_.unclipped_torque(error_rad_s, integral_rad);
    const model::Vec3 tau_nm = servo_.clip(unclipped_nm);
    for (int i = 0; i < 3; ++i) {
      mobility_forces[i + 1] += tau_nm[i];
      zdot[z_ + kZTorque + i] = tau_nm[i] * p.inv_dt_1_s;
      zdot[z_ + kZExcess + i] = (unclipped_nm[i] - tau_nm[i]) * p.inv_dt_1_s;
    }
  }

  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }  // an actuator, not a spring

  const ServoPeriod& period(const SimTK::State& s) const {
    return SimTK::Value<ServoPeriod>::downcast(s.getDiscreteVariable(forces_.getMySubsystemIndex(), period_)).get();
  }
  ServoPeriod& upd_period(SimTK::State& s) const {
    return SimTK::Value<ServoPeriod>::updDowncast(s.updDiscreteVariable(forces_.getMySubsystemIndex(), period_)).upd();
  }
  // Servo Z values of this subsystem (offset by z_index()).
  SimTK::ZIndex z_index() const { return z_; }

 private:
  const SimTK::GeneralForceSubsystem& forces_;
  const JointRateServo& servo_;
  // Allocated once at topology time.
  mutable SimTK::ZIndex z_;
  mutable SimTK::DiscreteVariableIndex period_;
};

}  // namespace

struct SimbodyPlant::Impl {
  Impl(const model::ModelParams& p, const PlantOptions& o);

  const SimTK::State& state() const { return integrator->getState(); }
  const SimTK::State& realized(SimTK::Stage stage) const {
    system.realize(state(), stage);
    return state();
  }
  // Holds tau_nm on the joints and integrates exactly to t_next_s.
  void advance(const model::Vec3& tau_nm, double t_next_s);
  // Integrates exactly to t_next_s with whatever forces the state now holds.
  void integrate_to(double t_next_s);
  // Makes `next` the integrator, starting from the current state changed by `prepare`.
  template <class Prepare>
  void switch_to(SimTK::Integrator& next, Prepare prepare);

  model::ModelParams params;
  PlantOptions options;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter;
  SimTK::GeneralForceSubsystem forces;
  SimTK::Force::DiscreteForces held_forces;
  SimTK::MobilizedBody::Slider cart;
  std::array<SimTK::MobilizedBody::Pin, 3> links;
  // Torque mode keeps its integrator and step history untouched by velocity mode; velocity mode
  // has its own, with its own error tolerance and step cap (PlantOptions).
  std::unique_ptr<SimTK::Integrator> torque_integrator;
  std::unique_ptr<SimTK::Integrator> servo_integrator;
  SimTK::Integrator* integrator = nullptr;  // the one holding the current state
  IntegratorCounts counts;
  JointRateServo servo;
  const ServoForce* servo_force = nullptr;  // owned by the force subsystem
  SimTK::Vector held_tau;                   // [x_b, q1, q2, q3] generalized forces for DiscreteForces
  bool last_limited = false;
};

void SimbodyPlant::Impl::advance(const model::Vec3& tau_nm, double t_next_s) {
  SimTK::State& s = integrator->updAdvancedState();
  for (int i = 0; i < 3; ++i) held_tau[i + 1] = tau_nm[i];
  held_forces.setAllMobilityForces(s, held_tau);
  integrate_to(t_next_s);
}

void SimbodyPlant::Impl::integrate_to(double t_next_s) {
  const std::int64_t steps0 = integrator->getNumStepsTaken(), attempts0 = integrator->getNumStepsAttempted(),
                     realizations0 = integrator->getNumRealizations();
  // Only discrete forces or Z changed: keep the step-size history (much cheaper than initialize()).
  integrator->reinitialize(SimTK::Stage::Dynamics, false);
  // The scheduled event time makes the integrator stop exactly on the boundary, not interpolate.
  for (int calls = 0; integrator->getAdvancedTime() < t_next_s; ++calls) {
    if (calls == kMaxStepCallsPerPeriod)
      throw std::runtime_error("SimbodyPlant: integrator did not reach t = " + std::to_string(t_next_s));
    integrator->stepTo(t_next_s, t_next_s);
  }
  counts.steps_taken += integrator->getNumStepsTaken() - steps0;
  counts.steps_attempted += integrator->getNumStepsAttempted() - attempts0;
  counts.realizations += integrator->getNumRealizations() - realizations0;
}

template <class Prepare>
void SimbodyPlant::Impl::switch_to(SimTK::Integrator& next, Prepare prepare) {
  SimTK::State s = integrator->getState();
  prepare(s);
  next.initialize(s);
  integrator = &next;
}

SimbodyPlant::Impl::Impl(const model::ModelParams& p, const PlantOptions& o)
    : params(p),
      options(o),
      matter(system),
      forces(system),
      held_forces(forces, matter),
      cart(matter.Ground(), SimTK::Transform(), cart_body(p.cart_mass_kg), SimTK::Transform()),
      held_tau(kNumMobilities, 0.0) {
  // Slider: translation along the common X; Pin: rotation about the common Z (CCW positive).
  SimTK::MobilizedBody parent = cart;
  SimTK::Vec3 joint_in_parent(0);
  for (int i = 0; i < 3; ++i) {
    links[i] = SimTK::MobilizedBody::Pin(parent, SimTK::Transform(joint_in_parent), link_body(p.links[i]),
                                         SimTK::Transform());
    parent = links[i];
    joint_in_parent = SimTK::Vec3(p.links[i].length_m, 0, 0);
  }

  // Spring rest length 0: x_b = 0 is the unloaded base.
  SimTK::Force::MobilityLinearSpring(forces, cart, SimTK::MobilizerQIndex(0), p.base_stiffness_n_m, 0.0);
  if (o.base_damping)
    SimTK::Force::MobilityLinearDamper(forces, cart, SimTK::MobilizerUIndex(0), p.base_damping_n_s_m);
  if (o.joint_friction)
    for (int i = 0; i < 3; ++i)
      SimTK::Force::MobilityLinearDamper(forces, links[i], SimTK::MobilizerUIndex(0), p.joint_friction_n_m_s[i]);

  const double no_limit = std::numeric_limits<double>::infinity();
  servo = JointRateServo(o.velocity_servo, o.torque_limits ? p.limits.tau_nm : model::Vec3::Constant(no_limit));
  // Added last: the torque-mode force sum is the same as without it (it adds nothing there).
  auto* servo_impl = new ServoForce(forces, servo);
  SimTK::Force::Custom(forces, servo_impl);
  servo_force = servo_impl;

  system.realizeTopology();
  SimTK::State s = system.getDefaultState();
  system.realizeModel(s);
  // The whole class indexes Q/U as [x_b, q1, q2, q3]; make sure Simbody agrees.
  if (s.getNQ() != kNumMobilities || s.getNU() != kNumMobilities || cart.getFirstUIndex(s) != 0 ||
      cart.getFirstQIndex(s) != 0)
    throw std::logic_error("SimbodyPlant: unexpected mobility layout");
  for (int i = 0; i < 3; ++i)
    if (links[i].getFirstUIndex(s) != i + 1 || links[i].getFirstQIndex(s) != i + 1)
      throw std::logic_error("SimbodyPlant: unexpected mobility layout");

  if (!(o.servo_integrator_accuracy > 0) || o.servo_min_steps_per_period < 1)
    throw std::invalid_argument("SimbodyPlant: servo_integrator_accuracy must be > 0 and servo_min_steps_per_period >= 1");
  torque_integrator = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
  torque_integrator->setAccuracy(o.integrator_accuracy);
  torque_integrator->initialize(s);
  servo_integrator = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
  servo_integrator->setAccuracy(o.servo_integrator_accuracy);
  integrator = torque_integrator.get();
}

SimbodyPlant::SimbodyPlant(const model::ModelParams& params, const PlantOptions& options)
    : impl_(std::make_unique<Impl>(params, options)) {}

SimbodyPlant::~SimbodyPlant() = default;

void SimbodyPlant::reset(const model::RobotState& initial, double t0_s) {
  Impl& m = *impl_;
  SimTK::State s = m.system.getDefaultState();
  s.setTime(t0_s);
  s.updQ()[0] = initial.base_x_m;
  s.updU()[0] = initial.base_dx_m_s;
  for (int i = 0; i < 3; ++i) {
    s.updQ()[i + 1] = initial.q[i];
    s.updU()[i + 1] = initial.dq[i];
  }
  m.system.realizeModel(s);
  if (m.options.lock_joints)
    for (const auto& link : m.links) link.lock(s, SimTK::Motion::Position);
  m.held_forces.setAllMobilityForces(s, SimTK::Vector(kNumMobilities, 0.0));
  m.held_tau = 0;
  m.torque_integrator->initialize(s);
  m.integrator = m.torque_integrator.get();
  m.servo.reset();
  m.last_limited = false;
}

double SimbodyPlant::time_s() const { return impl_->state().getTime(); }

model::RobotState SimbodyPlant::state() const {
  const SimTK::State& s = impl_->state();
  model::RobotState out;
  out.base_x_m = s.getQ()[0];
  out.base_dx_m_s = s.getU()[0];
  for (int i = 0; i < 3; ++i) {
    out.q[i] = s.getQ()[i + 1];
    out.dq[i] = s.getU()[i + 1];
  }
  return out;
}

double SimbodyPlant::base_acceleration_m_s2() const {
  return impl_->realized(SimTK::Stage::Acceleration).getUDot()[0];
}

model::Vec4 SimbodyPlant::generalized_acceleration() const {
  const SimTK::Vector& udot = impl_->realized(SimTK::Stage::Acceleration).getUDot();
  return {udot[0], udot[1], udot[2], udot[3]};
}

model::Vec3 SimbodyPlant::step(const model::Vec3& tau_nm, double dt_s) {
  Impl& m = *impl_;
  if (!tau_nm.allFinite()) throw std::invalid_argument("SimbodyPlant::step: non-finite torque");
  if (!(dt_s > 0) || !std::isfinite(dt_s)) throw std::invalid_argument("SimbodyPlant::step: dt_s must be > 0");

  model::Vec3 applied = tau_nm;
  m.last_limited = false;
  if (m.options.torque_limits) {
    for (int i = 0; i < 3; ++i) {
      const double limit = m.params.limits.tau_nm[i];
      if (std::abs(applied[i]) > limit) {
        applied[i] = std::copysign(limit, applied[i]);
        m.last_limited = true;
      }
    }
  }

  m.servo.reset();  // the controller drives the torques now: a later velocity mode starts afresh
  if (m.integrator != m.torque_integrator.get())
    m.switch_to(*m.torque_integrator, [&](SimTK::State& s) { m.servo_force->upd_period(s).active = false; });
  m.advance(applied, m.integrator->getAdvancedTime() + dt_s);
  return applied;
}

model::Vec3 SimbodyPlant::step_velocity(const model::Vec3& dq_ref_rad_s, double dt_s) {
  Impl& m = *impl_;
  if (!dq_ref_rad_s.allFinite()) throw std::invalid_argument("SimbodyPlant::step_velocity: non-finite dq_ref");
  if (!(dt_s > 0) || !std::isfinite(dt_s)) throw std::invalid_argument("SimbodyPlant::step_velocity: dt_s must be > 0");
  if (!m.servo.configured())
    throw std::invalid_argument("SimbodyPlant::step_velocity: no velocity servo configured (PlantOptions::velocity_servo)");

  // Taken into account when the integrator is initialised and after each step (dt_s rarely changes).
  m.servo_integrator->setMaximumStepSize(kServoStepCapSlack * dt_s / m.options.servo_min_steps_per_period);
  if (m.integrator != m.servo_integrator.get()) {
    // Entering velocity mode: the servo replaces the held torque.
    m.switch_to(*m.servo_integrator, [&](SimTK::State& s) {
      for (int i = 0; i < 3; ++i) m.held_tau[i + 1] = 0;
      m.held_forces.setAllMobilityForces(s, m.held_tau);
    });
  }
  SimTK::State& s = m.integrator->updAdvancedState();
  const SimTK::SubsystemIndex forces = m.forces.getMySubsystemIndex();
  const SimTK::ZIndex z = m.servo_force->z_index();
  const double t0_s = s.getTime();
  const model::Vec3 q0_rad(s.getQ()[1], s.getQ()[2], s.getQ()[3]);
  ServoPeriod& period = m.servo_force->upd_period(s);
  period.active = true;
  period.t0_s = t0_s;
  period.inv_dt_1_s = 1 / dt_s;
  period.dq_ref_rad_s = dq_ref_rad_s;
  period.integral0_rad = m.servo.integral_rad();
  period.q0_rad = q0_rad;
  SimTK::Vector& z_values = s.updZ(forces);
  for (int i = 0; i < kNumServoZ; ++i) z_values[z + i] = 0;

  m.integrate_to(t0_s + dt_s);

  const SimTK::State& end = m.integrator->getAdvancedState();
  const SimTK::Vector& z_end = end.getZ(forces);
  const model::Vec3 q1_rad(end.getQ()[1], end.getQ()[2], end.getQ()[3]);
  const model::Vec3 tau_average_nm(z_end[z + kZTorque], z_end[z + kZTorque + 1], z_end[z + kZTorque + 2]);
  const model::Vec3 excess_average_nm(z_end[z + kZExcess], z_end[z + kZExcess + 1], z_end[z + kZExcess + 2]);
  m.servo.end_period(dq_ref_rad_s * dt_s - (q1_rad - q0_rad), excess_average_nm * dt_s);
  m.last_limited = m.servo.last_limited();
  return tau_average_nm;
}

bool SimbodyPlant::last_torque_limited() const { return impl_->last_limited; }

SimbodyPlant::IntegratorCounts SimbodyPlant::integrator_counts() const { return impl_->counts; }

model::Mat4 SimbodyPlant::mass_matrix() const {
  SimTK::Matrix M;
  impl_->matter.calcM(impl_->realized(SimTK::Stage::Position), M);
  model::Mat4 out;
  for (int r = 0; r < kNumMobilities; ++r)
    for (int c = 0; c < kNumMobilities; ++c) out(r, c) = M(r, c);
  return out;
}

model::Vec4 SimbodyPlant::coriolis() const {
  SimTK::Vector residual;
  // Empty vectors mean zero applied forces and zero udot: the residual is then c(z, z').
  impl_->matter.calcResidualForceIgnoringConstraints(impl_->realized(SimTK::Stage::Velocity), SimTK::Vector(),
                                                     SimTK::Vector_<SimTK::SpatialVec>(), SimTK::Vector(),
                                                     residual);
  return {residual[0], residual[1], residual[2], residual[3]};
}

model::Vec2 SimbodyPlant::tip_position() const {
  const SimTK::Vec3 tip = impl_->links[2].findStationLocationInGround(
      impl_->realized(SimTK::Stage::Position), SimTK::Vec3(impl_->params.links[2].length_m, 0, 0));
  return {tip[0], tip[1]};
}

double SimbodyPlant::mechanical_energy() const {
  const SimTK::State& s = impl_->realized(SimTK::Stage::Dynamics);
  return impl_->system.calcKineticEnergy(s) + impl_->system.calcPotentialEnergy(s);
}

}  // namespace trep::plant_sim
