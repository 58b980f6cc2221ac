#pragma once
// The Simbody plant behind the plant seam: steps one control period on advance() (lockstep or
// paced by the wall clock), torque commands held (ZOH), joint rate commands through the plant's
// joint rate servo. Every field of its samples is exact (simulator truth at the boundary).
#include <memory>
#include <string>

#include "trep/plant/backend.hpp"
#include "trep/plant_sim/simbody_plant.hpp"

namespace trep::plant_sim {

class SimBackend : public plant::Backend {
 public:
  SimBackend(const model::ModelParams& params, const PlantOptions& options, const model::RobotState& initial,
             double period_s);
  ~SimBackend() override;

  plant::Capabilities capabilities() const override;
  plant::Status configure() override;
  plant::Status activate() override;
  plant::Status read(plant::Sample& out) override;
  plant::Status write(const plant::Command& command) override;
  plant::Status advance() override;
  plant::Status deactivate() override;
  std::string last_error() const override { return error_; }

 private:
  plant::Status failed(const std::string& what);

  const model::ModelParams params_;
  const PlantOptions options_;
  const model::RobotState initial_;
  const double period_s_;
  std::unique_ptr<SimbodyPlant> plant_;
  plant::Command command_;
  model::Vec3 tau_applied_ = model::Vec3::Zero();
  bool torque_limited_ = false;
  std::string error_;
};

}  // namespace trep::plant_sim
