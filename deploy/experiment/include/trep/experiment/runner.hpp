#pragma once
// The experiment runner, the main job's logic above the supervisor: every run of a deploy config
// through the graph, each run's metrics from its log (checked against what the supervisor saw
// live), the friction identified from a run's log for the runs that use it, metrics.json and the
// Fig. 6 panels.
#include "trep/deploy/launcher.hpp"

namespace trep::experiment {

// Runs every configured run; returns the process exit code (0 all good, 130 interrupted).
int run_experiment(const deploy::LaunchConfig& config);

}  // namespace trep::experiment
