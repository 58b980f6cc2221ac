// trep_trajectory: publishes the reference plan (see trajectory_node.hpp).
#include "trep/components/shutdown.hpp"
#include "trep/trajectory/trajectory_app.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R trajectory: publishes the tip reference plan on trep/trajectory (durable)"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::trajectory::TrajectoryNodeOptions options;
  trep::trajectory::add_trajectory_flags(app, options);
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_trajectory")) return *code;
  return trep::run_main("trep_trajectory", common, [&] { return trep::trajectory::run_trajectory(common, options); });
}
