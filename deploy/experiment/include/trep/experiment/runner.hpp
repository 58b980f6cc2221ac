#pragma once
// The experiment runner, the main job's logic above the supervisor: every run of a deploy config
// through the graph, each run's metrics from its log (checked against what the supervisor saw
// live), the friction identified from a run's log for the runs that use it, metrics.json and the
// Fig. 6 panels.
#include <optional>
#include <string>

#include "trep/deploy/launcher.hpp"
#include "trep/experiment/metrics.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/model/model.hpp"

namespace trep::experiment {

// Runs every configured run; returns the process exit code (0 all good, 130 interrupted).
int run_experiment(const deploy::LaunchConfig& config);

// The friction model file `run`'s controller loads ("" for none): its own, or `identified_file`
// for `friction: identified`, scaled by its friction_scale into `output_dir`.
std::string friction_file_for(const deploy::RunSpec& run, const std::string& identified_file, const std::string& output_dir);

struct MeasuredRun {
  RunMetrics metrics;
  std::optional<RunLog> log;  // without the logger: none (the metrics are the supervisor's live ones)
};

// One run through its graph: its metrics from its log, which must agree with the live ones. Throws
// deploy::RunInterrupted on Ctrl-C, std::runtime_error naming what failed.
MeasuredRun measure_run(const deploy::LaunchConfig& config, const model::TrepModel& model, const deploy::RunSpec& run,
                        const std::string& friction_file);

}  // namespace trep::experiment
