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

int JointRateServo::samples_per_period(double dt_s) const {
  const double samples = gains_.rate_hz * dt_s;
  const double rounded = std::round(samples);
  if (!(rounded >= 1) || std::abs(samples - rounded) > 1e-9)
    throw std::invalid_argument("JointRateServo: rate_hz " + std::to_string(gains_.rate_hz) + " times dt " +
                                std::to_string(dt_s) + " s is not a positive whole number of samples");
  return static_cast<int>(rounded);
}

model::Vec3 JointRateServo::update(const model::Vec3& dq_ref_rad_s, const model::Vec3& dq_rad_s, double h_s) {
  const model::Vec3 error = dq_ref_rad_s - dq_rad_s;
  const model::Vec3 integral = integral_rad_ + h_s * error;
  model::Vec3 tau = gains_.kp_n_m_s_rad.cwiseProduct(error) + gains_.ki_n_m_rad.cwiseProduct(integral);
  last_limited_ = false;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(tau[i]) > tau_limit_nm_[i]) {
      const bool winds_up = error[i] * tau[i] > 0;  // integrating would push further into the limit
      tau[i] = std::copysign(tau_limit_nm_[i], tau[i]);
      last_limited_ = true;
      if (winds_up) continue;
    }
    integral_rad_[i] = integral[i];
  }
  return tau;
}

struct SimbodyPlant::Impl {
  Impl(const model::ModelParams& p, const PlantOptions& o);

  const SimTK::State& state() const { return integrator->getState(); }
  const SimTK::State& realized(SimTK::Stage stage) const {
    system.realize(state(), stage);
    return state();
  }
  // Holds tau_nm on the joints and integrates exactly to t_next_s.
  void advance(const model::Vec3& tau_nm, double t_next_s);

  model::ModelParams params;
  PlantOptions options;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter;
  SimTK::GeneralForceSubsystem forces;
  SimTK::Force::DiscreteForces held_forces;
  SimTK::MobilizedBody::Slider cart;
  std::array<SimTK::MobilizedBody::Pin, 3> links;
  std::unique_ptr<SimTK::Integrator> integrator;
  JointRateServo servo;
  bool last_limited = false;
};

void SimbodyPlant::Impl::advance(const model::Vec3& tau_nm, double t_next_s) {
  SimTK::State& s = integrator->updAdvancedState();
  SimTK::Vector f(kNumMobilities, 0.0);
  for (int i = 0; i < 3; ++i) f[i + 1] = tau_nm[i];
  held_forces.setAllMobilityForces(s, f);
  // Only a discrete force changed: keep the step-size history (much cheaper than initialize()).
  integrator->reinitialize(SimTK::Stage::Dynamics, false);
  // The scheduled event time makes the integrator stop exactly on the boundary, not interpolate.
  for (int calls = 0; integrator->getAdvancedTime() < t_next_s; ++calls) {
    if (calls == kMaxStepCallsPerPeriod)
      throw std::runtime_error("SimbodyPlant::step: integrator did not reach t = " + std::to_string(t_next_s));
    integrator->stepTo(t_next_s, t_next_s);
  }
}

SimbodyPlant::Impl::Impl(const model::ModelParams& p, const PlantOptions& o)
    : params(p),
      options(o),
      matter(system),
      forces(system),
      held_forces(forces, matter),
      cart(matter.Ground(), SimTK::Transform(), cart_body(p.cart_mass_kg), SimTK::Transform()) {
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

  const double no_limit = std::numeric_limits<double>::infinity();
  servo = JointRateServo(o.velocity_servo, o.torque_limits ? p.limits.tau_nm : model::Vec3::Constant(no_limit));
  integrator = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
  integrator->setAccuracy(o.integrator_accuracy);
  integrator->initialize(s);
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
  m.integrator->initialize(s);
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
  m.advance(applied, m.integrator->getAdvancedTime() + dt_s);
  return applied;
}

model::Vec3 SimbodyPlant::step_velocity(const model::Vec3& dq_ref_rad_s, double dt_s) {
  Impl& m = *impl_;
  if (!dq_ref_rad_s.allFinite()) throw std::invalid_argument("SimbodyPlant::step_velocity: non-finite dq_ref");
  if (!(dt_s > 0) || !std::isfinite(dt_s)) throw std::invalid_argument("SimbodyPlant::step_velocity: dt_s must be > 0");
  const int samples = m.servo.samples_per_period(dt_s);
  const double t0_s = m.integrator->getAdvancedTime();
  model::Vec3 tau_sum = model::Vec3::Zero();
  m.last_limited = false;
  for (int k = 1; k <= samples; ++k) {
    const SimTK::Vector& u = m.integrator->getAdvancedState().getU();
    const model::Vec3 tau = m.servo.update(dq_ref_rad_s, model::Vec3(u[1], u[2], u[3]), dt_s / samples);
    m.last_limited = m.last_limited || m.servo.last_limited();
    tau_sum += tau;
    // The last sample ends exactly where a torque step of dt_s would.
    m.advance(tau, k == samples ? t0_s + dt_s : t0_s + dt_s * k / samples);
  }
  return tau_sum / samples;
}

bool SimbodyPlant::last_torque_limited() const { return impl_->last_limited; }

SimbodyPlant::IntegratorCounts SimbodyPlant::integrator_counts() const {
  const SimTK::Integrator& integrator = *impl_->integrator;
  return {integrator.getNumStepsTaken(), integrator.getNumStepsAttempted(), integrator.getNumRealizations()};
}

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
