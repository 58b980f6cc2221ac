// trep_plant_sim: the Simbody stand-in for TREP-R behind the plant seam (components/plant).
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
  trep::plant_sim::PlantOptions sim;
  std::string clock = "lockstep";
  double base_x0 = 0;
  trep::plant::add_plant_node_flags(app, options, clock);
  // Simbody asserts on an accuracy of 1 or more; below 1e-12 a step costs more than the period.
  app.add_option("--accuracy", sim.integrator_accuracy, "integrator accuracy (default 1e-8)")
      ->check(trep::finite_in(1e-12, 1e-2));
  app.add_option("--base-x0", base_x0, "initial base deflection [m] (default: the model's)")
      ->check(trep::finite_in(-trep::model::kMaxBaseDeflectionM, trep::model::kMaxBaseDeflectionM, "m"));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_plant_sim")) return *code;
  return trep::run_main("trep_plant_sim", common, [&] {
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    trep::plant::finish_plant_node_flags(options, clock, model.control_period_s);
    sim.velocity_servo = model.velocity_servo;
    trep::model::RobotState initial = model.initial_state;
    if (app.count("--base-x0")) initial.base_x_m = base_x0;
    trep::plant_sim::SimBackend backend(model.params, sim, initial, model.control_period_s);
    // After every check, before the first DDS thread: they all inherit the policy.
    trep::plant::enter_realtime_scheduling(options);
    trep::dds::Participant participant("trep_plant_sim", common.dds());
    return trep::plant::run_plant_node(backend, model.params, options, participant);
  });
}
