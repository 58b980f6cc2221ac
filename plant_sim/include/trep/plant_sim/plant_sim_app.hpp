#pragma once
// trep_plant_sim's flags and body, shared by its own main and by a composed deployment's
// container (deploy/composed), so that the component gets exactly the options the process does.
#include <CLI/CLI.hpp>

#include <string>

#include "trep/components/app.hpp"
#include "trep/plant/plant_node.hpp"
#include "trep/plant_sim/sim_backend.hpp"

namespace trep::plant_sim {

struct PlantSimFlags {
  plant::PlantNodeOptions node;
  PlantOptions sim;
  std::string clock = "lockstep";
  double base_x0 = 0;
};

// The plant node's flags (--clock, --duration, --peers, ...) and --accuracy, --base-x0.
void add_plant_sim_flags(CLI::App& app, PlantSimFlags& flags);
// After parsing `app` (the one add_plant_sim_flags filled): builds the Simbody backend and runs the
// plant node (exit 0, or 3 for a fault or a safe stop); throws on start-up errors.
int run_plant_sim(const CommonOptions& common, PlantSimFlags flags, const CLI::App& app);

}  // namespace trep::plant_sim
