#pragma once
// The simulated plant process. Output: trep/plant/state every control period; input:
// trep/controller/command (torque mode), held constant over the period.
// Clock modes: lockstep (publish state k, wait for the command answering k, then step:
// deterministic, as fast as the graph allows) and realtime (steps on the wall clock; a command
// that misses its deadline is counted and the previous one held).
#include <string>

#include "trep/components/dds.hpp"
#include "trep/model/model.hpp"
#include "trep/plant_sim/simbody_plant.hpp"

namespace trep::plant_sim {

enum class ClockMode { Lockstep, Realtime };
ClockMode parse_clock_mode(const std::string& name);  // throws std::invalid_argument

struct PlantNodeOptions {
  ClockMode clock = ClockMode::Lockstep;
  double duration_s = 0;          // 0: the scenario's circle + hold
  int expect_state_readers = 1;   // wait for this many matched state readers before the first state
  double start_timeout_s = 30;
  double command_timeout_s = 10;  // lockstep: no answer within this is a failure
  double deadline_fraction = 0.8; // realtime: the command must arrive within this part of the period
  PlantOptions sim;
  model::RobotState initial;      // default: the model's initial state
};

int run_plant_node(const model::TrepModel& model, const PlantNodeOptions& options, const dds::DdsOptions& dds);

}  // namespace trep::plant_sim
