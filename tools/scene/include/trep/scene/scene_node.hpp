#pragma once
// trep_scene: the robot as a Foxglove 3D scene on trep/viz/scene (foxglove::SceneUpdate, see
// scene_message.hpp), one update per `every` plant states. Reads trep/plant/state best-effort
// (as the live view: the plant never waits for it) and the plan on trep/trajectory (latched);
// reports on trep/lifecycle as trep_scene.
#include <cstdint>
#include <string>
#include <vector>

#include "trep/components/dds.hpp"
#include "trep/model/model.hpp"

namespace trep::scene {

struct SceneOptions {
  std::uint64_t every = 20;          // an update for each state whose seq is a multiple of this (1 kHz / 20 = 50 Hz)
  std::size_t path_points = 250;     // the tip path: the last this many drawn tips (5 s at 50 Hz)
  int reference_points = 100;        // the plan's reference, sampled evenly over the plan
  std::vector<std::string> peers;    // the graph's processes: their readers of trep/viz/scene match before READY
  double start_timeout_s = 30;       // that wait's bound
};

// Serves until Shutdown is requested. Throws std::runtime_error if the peers' readers do not match
// within the start timeout (naming them).
int run_scene(const model::ModelParams& params, const SceneOptions& options, const dds::DdsOptions& dds_options);

}  // namespace trep::scene
