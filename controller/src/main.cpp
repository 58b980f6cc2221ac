// trep_controller: the control-law process (see controller_node.hpp).
#include "trep/components/app.hpp"
#include "trep/components/realtime.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/controller/controller_node.hpp"
#include "trep/controller/friction_model.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R controller: answers every trep/plant/state with a trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  std::string law = "pivs";
  app.add_option("--law", law, "control law: pivs (default), pinv (b_b = 0), pivs_velocity, pinv_velocity (b_b = 0), scvs, pivs_sr");
  std::string friction_file;
  app.add_option("--friction", friction_file,
                 "identified joint friction model (YAML viscous_n_m_s_rad: [3]) for pivs_sr's feed-forward")
      ->check(CLI::ExistingFile);
  int command_readers = 1, diagnostics_readers = 0, estimate_readers = 0;
  app.add_option("--estimate-readers", estimate_readers,
                 "readers of trep/controller/base_estimate that must match before the first answer (default 0)")
      ->check(trep::integer_in(0, trep::kMaxReaders));
  double start_timeout_s = 30;
  std::string peers;
  trep::add_peers_option(app, peers);
  app.add_option("--command-readers", command_readers,
                 "readers of the command that must match before the first answer (default 1: the plant)")
      ->check(trep::integer_in(0, trep::kMaxReaders));
  app.add_option("--diagnostics-readers", diagnostics_readers,
                 "readers of the diagnostics that must match before the first answer (default 0)")
      ->check(trep::integer_in(0, trep::kMaxReaders));
  int rt_priority = 0;
  app.add_option("--rt-priority", rt_priority,
                 "SCHED_FIFO priority and locked memory for every thread, for a real-time plant (default 0: normal scheduling)")
      ->check(trep::integer_in(0, 99));
  app.add_option("--start-timeout", start_timeout_s, "seconds to wait for those readers (default 30)")
      ->check(trep::positive_up_to(trep::kMaxStartTimeoutS, "s"));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_controller")) return *code;
  return trep::run_main("trep_controller", common, [&] {
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    trep::controller::ControllerNodeOptions options;
    options.law = trep::controller::parse_law(law);
    options.params = trep::controller::law_params(model);
    options.base_estimator.period_s = model.control_period_s;
    if (!friction_file.empty()) options.params.friction = trep::controller::load_friction_model(friction_file);
    options.command_readers = command_readers;
    options.diagnostics_readers = diagnostics_readers;
    options.estimate_readers = estimate_readers;
    options.start_timeout_s = start_timeout_s;
    options.peers = trep::dds::parse_peers(peers, "--peers");
    // After every check, before the first DDS thread: they all inherit the policy.
    if (rt_priority > 0) trep::log_realtime(trep::enter_realtime(rt_priority), rt_priority);
    trep::controller::ControllerNode node(model.params, options, common.dds());
    return node.run();
  });
}
