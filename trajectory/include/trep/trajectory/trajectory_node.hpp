#pragma once
// The trajectory process: builds the plan (the scenario circle or a YAML segment list) starting
// at the tip of the first PlantState (or of the model's initial state) and publishes it on
// trep/trajectory with durable QoS, so a controller that joins later gets the same plan.
#include <optional>
#include <string>

#include "trep/components/dds.hpp"
#include "trep/model/model.hpp"

namespace trep::trajectory {

struct TrajectoryNodeOptions {
  std::string plan_file;               // empty: the model's scenario circle
  std::optional<double> radius_m;      // circle radius override (e.g. the near-singular variant)
  std::string radius_source = "scenario.circle.radius_m";  // the flag or key the radius came from, for errors
  bool start_from_model = false;       // start at the model's initial tip instead of the plant's
  double start_timeout_s = 600;        // no first plant state within this: exit 2, naming the wait
};

int run_trajectory_node(const model::TrepModel& model, const TrajectoryNodeOptions& options,
                        const dds::DdsOptions& dds);

}  // namespace trep::trajectory
