// trep_robot_emulator: TREP-R's I/O computer on loopback, speaking PROTOCOL.md over the Simbody plant.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "trep/components/app.hpp"
#include "trep/components/realtime.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/hw_bridge/emulator.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  trep::hw_bridge::EstopInput::install();
  const std::string name = "trep_robot_emulator";
  CLI::App app{"TREP-R device emulator: sends a sensor packet every period to the bridge and applies its joint rate "
               "commands to the Simbody plant (hw_bridge/PROTOCOL.md). SIGUSR1 presses the e-stop, SIGUSR2 releases it."};
  trep::CommonOptions common;
  std::string config_file = trep::source_path("hw_bridge/emulator.yaml");
  std::string device_file = trep::source_path("hw_bridge/device.yaml");
  std::string bridge, log_file;
  int port = -1;
  double duration_s = 0, estop_at_s = 0, delay_us = 0, loss = 0, paced_timeout_s = 0;
  long seed = 0;
  std::vector<double> initial_q_deg;
  bool paced = false;
  app.add_option("--config", config_file, "emulator YAML: noise, true gauge offset, delay, loss (default hw_bridge/emulator.yaml)");
  app.add_option("--device", device_file, "device YAML: scales, addresses, watchdog (default hw_bridge/device.yaml)");
  app.add_option("--model", common.model_file, "TREP-R model YAML (default: model/trep_r.yaml)");
  app.add_option("--log-level", common.log_level, "trace, debug, info, warn, error (default: $TREP_LOG_LEVEL or info)")
      ->check(CLI::IsMember(trep::kLogLevels));
  int rt_priority = 81;
  app.add_option("--rt-priority", rt_priority,
                 "real time: SCHED_FIFO priority and locked memory (default 81, above the bridge; 0: normal scheduling)")
      ->check(trep::integer_in(0, 99));
  app.add_flag("--paced", paced, "step only on commands: send sensor k, wait for its answer, step (deterministic)");
  app.add_option("--paced-timeout", paced_timeout_s,
                 "--paced: seconds a period waits for its answer before it counts as missed (default: the config's)")
      ->check(trep::positive_up_to(60, "s"));
  app.add_option("--duration", duration_s, "robot time to run [s] (default 0: until stopped)")
      ->check(trep::finite_in(0, trep::kMaxRunS, "s"));
  app.add_option("--bridge", bridge, "HOST:PORT the sensor packets go to (default: the device file's transport.bridge)");
  app.add_option("--port", port, "own UDP port on 127.0.0.1, 0 = ephemeral (default: the device file's transport.robot)")
      ->check(trep::integer_in(0, 65535));
  app.add_option("--log", log_file, "CSV of what was applied, one line per period");
  app.add_option("--initial-q-deg", initial_q_deg, "initial joint angles [deg], e.g. 90,0,0 (default: the model's)")
      ->expected(3)->delimiter(',')->check(trep::finite_in(-360, 360, "deg"));
  app.add_option("--estop-at", estop_at_s, "press the e-stop at this robot time since the start [s]")
      ->check(trep::finite_in(0, trep::kMaxRunS, "s"));
  app.add_option("--seed", seed, "noise and loss seed (default: the config's)")->check(trep::integer_in(0, 2147483647L));
  app.add_option("--delay-us", delay_us, "one-way transport delay [us], each direction (default: the config's)")
      ->check(trep::finite_in(0, 1e6, "us"));
  app.add_option("--loss", loss, "packet loss probability per direction, e.g. 0.01 (default: the config's)")
      ->check(trep::finite_in(0, 1));
  if (const auto code = trep::parse_command_line(app, argc, argv, name)) return *code;
  return trep::run_main(name, common, [&] {
    namespace hw = trep::hw_bridge;
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    const hw::DeviceConfig device = hw::load_device_config(device_file, model.params.limits);
    hw::EmulatorConfig config = hw::load_emulator_config(config_file);
    if (app.count("--seed")) config.seed = static_cast<std::uint64_t>(seed);
    if (app.count("--delay-us")) config.delay_s = delay_us * 1e-6;
    if (app.count("--loss")) config.loss_probability = loss;
    if (app.count("--paced-timeout")) config.paced_timeout_s = paced_timeout_s;

    hw::EmulatorOptions options;
    options.paced = paced;
    options.duration_s = duration_s;
    options.log_path = log_file;
    options.bridge = device.bridge;
    if (!bridge.empty()) {
      try {
        options.bridge = hw::parse_endpoint(bridge);
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(std::string("--bridge: ") + e.what());
      }
    }
    if (options.bridge.port == 0) throw std::runtime_error("--bridge: port 0 is not an address to send to");
    options.local = device.robot;
    if (port >= 0) options.local.port = static_cast<std::uint16_t>(port);
    if (!initial_q_deg.empty()) {
      const trep::model::Vec3 q = trep::model::Vec3(initial_q_deg[0], initial_q_deg[1], initial_q_deg[2]) * (M_PI / 180.0);
      const trep::model::Limits& limits = model.params.limits;
      for (int j = 0; j < 3; ++j)
        if (q[j] < limits.q_min_rad[j] || q[j] > limits.q_max_rad[j])
          throw std::invalid_argument(fmt::format("--initial-q-deg: joint {} at {} deg is outside its limits [{:g}, {:g}] deg",
                                                  j + 1, initial_q_deg[j], limits.q_min_rad[j] * 180.0 / M_PI,
                                                  limits.q_max_rad[j] * 180.0 / M_PI));
      options.initial_q_rad = q;
    }
    if (app.count("--estop-at")) options.estop_at_s = estop_at_s;

    hw::RobotEmulator emulator(model, device, config, options);
    std::printf("%s: robot at %s, sending to %s (%s, period %g s, delay %g us, loss %g)\n", name.c_str(),
                emulator.local().to_string().c_str(), options.bridge.to_string().c_str(),
                paced ? "paced" : "real time", model.control_period_s, config.delay_s * 1e6, config.loss_probability);
    std::fflush(stdout);
    if (!paced && rt_priority > 0) trep::log_realtime(trep::enter_realtime(rt_priority), rt_priority);
    emulator.run();
    std::printf("%s: summary %s\n", name.c_str(), emulator.summary().c_str());
    std::fflush(stdout);
    return 0;
  });
}
