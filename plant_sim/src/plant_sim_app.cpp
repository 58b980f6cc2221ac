#include "trep/plant_sim/plant_sim_app.hpp"

namespace trep::plant_sim {

void add_plant_sim_flags(CLI::App& app, PlantSimFlags& flags) {
  plant::add_plant_node_flags(app, flags.node, flags.clock);
  // Simbody asserts on an accuracy of 1 or more; below 1e-12 a step costs more than the period.
  app.add_option("--accuracy", flags.sim.integrator_accuracy, "integrator accuracy (default 1e-8)")
      ->check(finite_in(1e-12, 1e-2));
  app.add_option("--base-x0", flags.base_x0, "initial base deflection [m] (default: the model's)")
      ->check(finite_in(-model::kMaxBaseDeflectionM, model::kMaxBaseDeflectionM, "m"));
}

int run_plant_sim(const CommonOptions& common, PlantSimFlags flags, const CLI::App& app) {
  const model::TrepModel model = model::load_model(common.model_path());
  plant::finish_plant_node_flags(flags.node, flags.clock, model.control_period_s);
  flags.sim.velocity_servo = model.velocity_servo;
  model::RobotState initial = model.initial_state;
  if (app.count("--base-x0")) initial.base_x_m = flags.base_x0;
  SimBackend backend(model.params, flags.sim, initial, model.control_period_s);
  // After every check, before the first DDS thread: they all inherit the policy.
  plant::enter_realtime_scheduling(flags.node);
  dds::Participant participant("trep_plant_sim", common.dds());
  return plant::run_plant_node(backend, model.params, flags.node, participant);
}

}  // namespace trep::plant_sim
