// trep_plant_sim: the Simbody stand-in for TREP-R (see plant_node.hpp).
#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/plant_sim/plant_node.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R simulated plant (Simbody): publishes trep/plant/state, applies trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::plant_sim::PlantNodeOptions options;
  std::string clock = "lockstep";
  double base_x0 = 0;
  app.add_option("--clock", clock, "lockstep (deterministic, default) or realtime");
  app.add_option("--duration", options.duration_s, "simulated time [s] (default: circle + hold of the model)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--expect-readers", options.expect_state_readers,
                 "state readers that must match before the first state (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--start-timeout", options.start_timeout_s, "seconds to wait for the graph to match (default 30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--command-timeout", options.command_timeout_s,
                 "lockstep: seconds to wait for each command before failing (default 10)")
      ->check(CLI::PositiveNumber);
  app.add_option("--deadline-fraction", options.deadline_fraction,
                 "realtime: part of the period a command may take before it counts as late (default 0.8)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--accuracy", options.sim.integrator_accuracy, "integrator accuracy (default 1e-8)")
      ->check(CLI::PositiveNumber);
  app.add_option("--base-x0", base_x0, "initial base deflection [m] (default: the model's)");
  CLI11_PARSE(app, argc, argv);
  return trep::run_main("trep_plant_sim", common, [&] {
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    options.clock = trep::plant_sim::parse_clock_mode(clock);
    options.initial = model.initial_state;
    options.sim.velocity_servo = model.velocity_servo;
    if (app.count("--base-x0")) options.initial.base_x_m = base_x0;
    return trep::plant_sim::run_plant_node(model, options, common.dds());
  });
}
