#include "trep/plant_sim/sim_backend.hpp"

#include <exception>

namespace trep::plant_sim {

using plant::Status;

SimBackend::SimBackend(const model::ModelParams& params, const PlantOptions& options, const model::RobotState& initial,
                       double period_s)
    : params_(params), options_(options), initial_(initial), period_s_(period_s) {}

SimBackend::~SimBackend() = default;

plant::Capabilities SimBackend::capabilities() const {
  plant::Capabilities c;
  c.lockstep = true;
  c.torque = true;
  c.velocity = options_.velocity_servo.configured();
  return c;
}

Status SimBackend::failed(const std::string& what) {
  error_ = what;
  return Status::Error;
}

Status SimBackend::configure() {
  try {
    plant_ = std::make_unique<SimbodyPlant>(params_, options_);
    return Status::Ok;
  } catch (const std::exception& e) {
    return failed(e.what());
  }
}

Status SimBackend::activate() {
  if (!plant_) return failed("not configured");
  plant_->reset(initial_);
  command_ = plant::Command{};
  tau_applied_.setZero();
  torque_limited_ = false;
  return Status::Ok;
}

Status SimBackend::read(plant::Sample& out) {
  out.stamp_s = plant_->time_s();
  out.state = plant_->state();
  const model::Vec4 ddz = plant_->generalized_acceleration();
  out.base_ddx_m_s2 = ddz[0];
  out.ddq_rad_s2 = ddz.tail<3>();
  out.tau_applied_nm = tau_applied_;
  out.torque_limited = torque_limited_;
  return Status::Ok;
}

Status SimBackend::write(const plant::Command& command) {
  command_ = command;
  return Status::Ok;
}

Status SimBackend::advance() {
  try {
    // Velocity commands go through the plant's joint rate servo (the real TREP-R is velocity-servoed).
    tau_applied_ = command_.mode == model::CommandMode::Velocity ? plant_->step_velocity(command_.dq_ref_rad_s, period_s_)
                                                                 : plant_->step(command_.tau_nm, period_s_);
    torque_limited_ = plant_->last_torque_limited();
    return Status::Ok;
  } catch (const std::exception& e) {
    return failed(e.what());
  }
}

Status SimBackend::deactivate() { return Status::Ok; }

}  // namespace trep::plant_sim
