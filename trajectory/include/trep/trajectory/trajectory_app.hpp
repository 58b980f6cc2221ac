#pragma once
// trep_trajectory's flags and body, shared by its own main and by a composed deployment's
// container (deploy/composed), so that the component gets exactly the options the process does.
#include <CLI/CLI.hpp>

#include "trep/components/app.hpp"
#include "trep/trajectory/trajectory_node.hpp"

namespace trep::trajectory {

// --plan, --radius, --start-timeout, --start-from-model.
void add_trajectory_flags(CLI::App& app, TrajectoryNodeOptions& options);
// After parsing (`common` parsed too): loads the model and runs the node; throws on start-up errors.
int run_trajectory(const CommonOptions& common, TrajectoryNodeOptions options);

}  // namespace trep::trajectory
