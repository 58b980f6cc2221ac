// trep_trajectory: publishes the reference plan (see trajectory_node.hpp).
#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/trajectory/trajectory_node.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R trajectory: publishes the tip reference plan on trep/trajectory (durable)"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::trajectory::TrajectoryNodeOptions options;
  app.add_option("--plan", options.plan_file, "YAML segment list (default: the model's scenario circle)")
      ->check(CLI::ExistingFile);
  app.add_option("--radius", options.radius_m, "circle radius [m] (default: the model's)")
      ->check(trep::finite_in(trep::kMinRadiusM, trep::kMaxRadiusM, "m"));
  app.add_option("--start-timeout", options.start_timeout_s,
                 "wait at most this long for the first plant state [s] (default 600)")
      ->check(trep::positive_up_to(trep::kMaxStartTimeoutS, "s"));
  app.add_flag("--start-from-model", options.start_from_model,
               "anchor the plan at the model's initial tip instead of the first plant state");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_trajectory")) return *code;
  options.radius_source = options.radius_m ? "--radius" : common.model_path() + ": scenario.circle.radius_m";
  return trep::run_main("trep_trajectory", common, [&] {
    return trep::trajectory::run_trajectory_node(trep::model::load_model(common.model_path()), options, common.dds());
  });
}
