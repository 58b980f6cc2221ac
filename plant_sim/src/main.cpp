// trep_plant_sim: the Simbody stand-in for TREP-R behind the plant seam (components/plant).
#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/plant/plant_node.hpp"
#include "trep/plant_sim/sim_backend.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R simulated plant (Simbody): publishes trep/plant/state, applies trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::plant::PlantNodeOptions options;
  trep::plant::DriverOptions& driver = options.driver;
  trep::plant_sim::PlantOptions sim;
  std::string clock = "lockstep";
  double base_x0 = 0;
  app.add_option("--clock", clock, "lockstep (deterministic, default) or realtime");
  app.add_option("--duration", driver.duration_s, "simulated time [s] (default: until the trajectory plan's end)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--expect-readers", options.expect_state_readers,
                 "state readers that must match before the first state (default 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--start-timeout", options.start_timeout_s, "seconds to wait for the graph to match (default 30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--command-timeout", driver.command_timeout_s,
                 "lockstep: seconds to wait for each command before failing (default 10)")
      ->check(CLI::PositiveNumber);
  app.add_option("--deadline-fraction", driver.deadline_fraction,
                 "realtime: part of the period a command may take before it counts as late (default 0.8)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--watchdog-periods", driver.watchdog_periods,
                 "realtime: periods without a fresh command before the safe stop latches (default 10, 0 off)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--accuracy", sim.integrator_accuracy, "integrator accuracy (default 1e-8)")
      ->check(CLI::PositiveNumber);
  app.add_option("--base-x0", base_x0, "initial base deflection [m] (default: the model's)");
  CLI11_PARSE(app, argc, argv);
  return trep::run_main("trep_plant_sim", common, [&] {
    for (const auto& [name, value] : {std::pair<const char*, double>{"--duration", driver.duration_s},
                                      {"--start-timeout", options.start_timeout_s},
                                      {"--command-timeout", driver.command_timeout_s},
                                      {"--deadline-fraction", driver.deadline_fraction},
                                      {"--accuracy", sim.integrator_accuracy},
                                      {"--base-x0", base_x0}})
      if (!std::isfinite(value)) throw std::invalid_argument(fmt::format("{}: expected a finite number", name));
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    driver.clock = trep::plant::parse_clock_mode(clock);
    driver.period_s = model.control_period_s;
    sim.velocity_servo = model.velocity_servo;
    trep::model::RobotState initial = model.initial_state;
    if (app.count("--base-x0")) initial.base_x_m = base_x0;
    trep::plant_sim::SimBackend backend(model.params, sim, initial, model.control_period_s);
    trep::dds::Participant participant("trep_plant_sim", common.dds());
    return trep::plant::run_plant_node(backend, model.params, options, participant);
  });
}
