#include "trep/trajectory/trajectory_app.hpp"

namespace trep::trajectory {

void add_trajectory_flags(CLI::App& app, TrajectoryNodeOptions& options) {
  app.add_option("--plan", options.plan_file, "YAML segment list (default: the model's scenario circle)")
      ->check(CLI::ExistingFile);
  app.add_option("--radius", options.radius_m, "circle radius [m] (default: the model's)")
      ->check(finite_in(kMinRadiusM, kMaxRadiusM, "m"));
  app.add_option("--start-timeout", options.start_timeout_s,
                 "wait at most this long for the first plant state [s] (default 600)")
      ->check(positive_up_to(kMaxStartTimeoutS, "s"));
  app.add_flag("--start-from-model", options.start_from_model,
               "anchor the plan at the model's initial tip instead of the first plant state");
}

int run_trajectory(const CommonOptions& common, TrajectoryNodeOptions options) {
  options.radius_source = options.radius_m ? "--radius" : common.model_path() + ": scenario.circle.radius_m";
  return run_trajectory_node(model::load_model(common.model_path()), options, common.dds());
}

}  // namespace trep::trajectory
