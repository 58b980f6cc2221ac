#include "trep/controller/controller_app.hpp"

#include "trep/components/realtime.hpp"
#include "trep/controller/controller_node.hpp"
#include "trep/controller/friction_model.hpp"

namespace trep::controller {

void add_controller_flags(CLI::App& app, ControllerFlags& flags) {
  app.add_option("--law", flags.law, "control law: pivs (default), pinv (b_b = 0), pivs_velocity, pinv_velocity (b_b = 0), scvs, pivs_sr");
  app.add_option("--friction", flags.friction_file,
                 "identified joint friction model (YAML viscous_n_m_s_rad: [3]) for pivs_sr's feed-forward")
      ->check(CLI::ExistingFile);
  app.add_option("--estimate-readers", flags.estimate_readers,
                 "readers of trep/controller/base_estimate that must match before the first answer (default 0)")
      ->check(integer_in(0, kMaxReaders));
  add_peers_option(app, flags.peers);
  app.add_option("--command-readers", flags.command_readers,
                 "readers of the command that must match before the first answer (default 1: the plant)")
      ->check(integer_in(0, kMaxReaders));
  app.add_option("--diagnostics-readers", flags.diagnostics_readers,
                 "readers of the diagnostics that must match before the first answer (default 0)")
      ->check(integer_in(0, kMaxReaders));
  app.add_option("--rt-priority", flags.rt_priority,
                 "SCHED_FIFO priority and locked memory for every thread, for a real-time plant (default 0: normal scheduling)")
      ->check(integer_in(0, 99));
  app.add_option("--start-timeout", flags.start_timeout_s, "seconds to wait for those readers (default 30)")
      ->check(positive_up_to(kMaxStartTimeoutS, "s"));
  app.add_option("--loop-transport", flags.loop_transport,
                 "how the state reader takes the plant's states: reliable (default), or best_effort (a lockstep plant "
                 "resends a state whose answer did not come; a repeated seq gets the same command again)");
}

int run_controller(const CommonOptions& common, const ControllerFlags& flags) {
  const model::TrepModel model = model::load_model(common.model_path());
  ControllerNodeOptions options;
  options.law = parse_law(flags.law);
  options.params = law_params(model);
  options.base_estimator.period_s = model.control_period_s;
  if (!flags.friction_file.empty()) options.params.friction = load_friction_model(flags.friction_file);
  options.command_readers = flags.command_readers;
  options.diagnostics_readers = flags.diagnostics_readers;
  options.estimate_readers = flags.estimate_readers;
  options.start_timeout_s = flags.start_timeout_s;
  options.peers = dds::parse_peers(flags.peers, "--peers");
  try {
    options.loop_transport = topics::parse_loop_transport(flags.loop_transport);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--loop-transport: ") + e.what());
  }
  // After every check, before the first DDS thread: they all inherit the policy.
  if (flags.rt_priority > 0) log_realtime(enter_realtime(flags.rt_priority), flags.rt_priority);
  ControllerNode node(model.params, options, common.dds());
  return node.run();
}

}  // namespace trep::controller
