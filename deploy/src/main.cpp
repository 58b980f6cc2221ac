// trep_launch: starts the whole graph from one deploy config (see launcher.hpp).
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "trep/components/realtime.hpp"
#include "trep/components/app.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/deploy/launcher.hpp"
#include "trep/deploy/supervisor.hpp"
#include "trep/experiment/runner.hpp"
#include "trep/experiment/sweep.hpp"
#include "trep/trajectory/trajectory.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R launcher: runs the process graph for every run (or every variant of the sweep) of a deploy "
               "config and writes metrics.json"};
  std::string config_file = trep::source_path("deploy/scenario.yaml");
  std::string bin_dir, output_dir, law, clock, plant, device, log_level, graph, qos_file, security_dir, host;
  int domain = -1, rt_priority = -1;
  unsigned jobs = trep::experiment::available_cores();
  double radius = 0;
  app.add_option("--config", config_file, "deploy YAML (default: deploy/scenario.yaml)")->check(CLI::ExistingFile);
  app.add_option("--bin-dir", bin_dir, "build tree holding the process executables (default: this program's)");
  app.add_option("--out", output_dir, "output folder (overrides output_dir)");
  app.add_option("--law", law, "run only this law (overrides runs)");
  app.add_option("--clock", clock, "lockstep or realtime (overrides clock)");
  std::string deployment;
  app.add_option("--deployment", deployment,
                 "processes (one per component, default) or composed (logger, trajectory, controller and plant in one "
                 "container process; overrides deployment)");
  std::string lockstep_transport;
  app.add_option("--lockstep-transport", lockstep_transport,
                 "lockstep runs: how the controller and the plant read each other, reliable or best_effort (a lost "
                 "sample is resent by seq; overrides lockstep.transport)")
      ->check(CLI::IsMember({"reliable", "best_effort"}));
  std::vector<int> cpus;
  app.add_option("--cpus", cpus,
                 "every process of the launch on these CPUs, e.g. 0 (a lockstep graph on one core; a sweep spreads its "
                 "jobs over them; overrides cpus)")
      ->delimiter(',')
      ->check(CLI::Range(0, 1023));
  app.add_option("--plant", plant, "the plant process: " + trep::deploy::plant_keys() + " (overrides plant)");
  app.add_option("--device", device, "hw: emulator (start trep_robot_emulator too) or robot (overrides hw.emulator)");
  app.add_option("--radius", radius, "circle radius [m] (overrides trajectory.radius_m)")
      ->check(trep::finite_in(trep::kMinRadiusM, trep::kMaxRadiusM, "m"));
  app.add_option("--rt-priority", rt_priority,
                 "real-time runs: SCHED_FIFO priority of the plant, the controller one below, the emulator one above "
                 "(overrides rt_priority, default 80; 0: normal scheduling)")
      ->check(trep::integer_in(0, 98));
  app.add_option("--domain", domain, "DDS domain id (overrides domain_id and $TREP_DOMAIN)")->check(trep::integer_in(0, 232));
  app.add_option("--qos", qos_file, "Fast DDS QoS profiles of every process (overrides qos), e.g. deploy/qos_udp.xml")
      ->check(CLI::ExistingFile);
  app.add_option("--graph", graph,
                 "graph id: the DDS partition trep.<graph> of every process, so launches sharing a domain never see "
                 "each other (overrides graph and $TREP_GRAPH; default: launch-<pid>)")
      ->check([](const std::string& g) { return trep::dds::graph_id_problem(g); });
  app.add_option("--jobs", jobs,
                 "a sweep's variants run at once, each in a graph of its own (default: the cores available, here " +
                     std::to_string(jobs) + "; 1: one after the other)")
      ->check(trep::integer_in(1, 256));
  long sweep_variant = -1;
  int sweep_domain = -1;
  app.add_option("--sweep-variant", sweep_variant, "internal: run only this variant of the sweep (a sweep's own launcher)")
      ->check(trep::integer_in(0, 1000000))
      ->group("");
  app.add_option("--sweep-domain", sweep_domain, "internal: that variant's domain")->check(trep::integer_in(0, 232))->group("");
  app.add_option("--host", host, "a graph split across hosts (the config's hosts:): start this host's processes only");
  bool no_logger = false, no_plots = false, secure = false, live_view = false, no_scene = false;
  app.add_flag("--live-view", live_view,
               "start trep_live_view with the logger: the graph live in Foxglove (overrides live_view.enabled; "
               "ws://127.0.0.1:8765 unless live_view.address/port say otherwise)");
  app.add_flag("--secure", secure,
               "DDS Security for the whole graph (overrides security.enabled): identities, grants and signed documents "
               "from security.dir (default out/security, made or refreshed by deploy/security/make_security.sh)");
  app.add_option("--security-dir", security_dir, "where the security material lives (overrides security.dir)");
  app.add_flag("--no-logger", no_logger, "run without the logger (metrics from the launcher's own subscription)");
  app.add_flag("--no-plots", no_plots, "do not draw the Fig. 6 panels");
  app.add_flag("--no-scene", no_scene, "run without trep_scene (the 3D scene on trep/viz/scene; overrides scene.enabled)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error (passed on to every process)")
      ->check(CLI::IsMember(trep::kLogLevels));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_launch")) return *code;
  trep::CommonOptions common;
  common.log_level = log_level;
  if (!log_level.empty()) setenv("TREP_LOG_LEVEL", log_level.c_str(), 1);  // the children inherit it
  return trep::run_main("trep_launch", common, [&] {
    // Relative paths in the config resolve against the repository root.
    trep::deploy::LaunchConfig config =
        trep::deploy::load_launch_config(config_file, trep::source_path(""));
    if (bin_dir.empty()) bin_dir = std::filesystem::canonical("/proc/self/exe").parent_path().parent_path().string();
    config.bin_dir = bin_dir;
    if (!output_dir.empty()) config.output_dir = std::filesystem::absolute(output_dir).string();
    if (app.count("--jobs") && !config.sweep)
      throw std::invalid_argument("--jobs: only a sweep's variants run in parallel, and " + config_file + " has no sweep");
    if (config.sweep && sweep_variant < 0) {
      // The progress line stands in for each run's info lines (the variants' own go to their folders).
      if (log_level.empty() && std::getenv("TREP_LOG_LEVEL") == nullptr) spdlog::set_level(spdlog::level::warn);
    }
    if (config.sweep) {
      // A sweep's lists say what its variants are; a flag that overrode them would make it another sweep.
      if (!law.empty()) throw std::invalid_argument("--law: the sweep's variants take their laws from sweep.law");
      if (radius > 0 && !config.sweep->radii_m.empty())
        throw std::invalid_argument("--radius: the sweep's variants take their radii from sweep.radius_m");
      if (!clock.empty() && clock != "lockstep")
        throw std::invalid_argument("--clock: a sweep's variants run lockstep, got '" + clock + "'");
      if (live_view) throw std::invalid_argument("--live-view: the live view serves one graph, and a sweep's variants run side by side");
    }
    if (!law.empty()) {
      trep::controller::parse_law(law);
      trep::deploy::RunSpec run;
      run.law = run.name = law;
      config.runs = {run};
    }
    if (!clock.empty()) {
      if (clock != "lockstep" && clock != "realtime")
        throw std::invalid_argument("--clock: expected lockstep or realtime, got '" + clock + "'");
      config.clock = clock;
      for (trep::deploy::RunSpec& run : config.runs) run.clock.clear();  // one clock for every run
    }
    if (!plant.empty()) {
      try {
        trep::deploy::plant_process(plant);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("--plant: ") + e.what());
      }
      config.plant = plant;
    }
    if (!device.empty()) {
      if (device != "emulator" && device != "robot")
        throw std::invalid_argument("--device: expected emulator or robot, got '" + device + "'");
      config.hw.emulator = device == "emulator";
    }
    if (radius > 0) {
      try {
        trep::trajectory::checked_circle(trep::model::load_model(config.model_file), radius);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("--radius: ") + e.what());
      }
      config.radius_m = radius;
    }
    if (no_logger) {
      config.logger = false;
      // Friction is identified from a run's log: without the logger, runs that need it cannot start.
      for (const trep::deploy::RunSpec& run : config.runs)
        if (run.friction == "identified")
          throw std::invalid_argument("--no-logger: run '" + run.name +
                                      "' uses the friction identified from a log (friction: identified)");
      config.identify_friction_from.clear();
    }
    if (no_plots) config.plots = false;
    if (no_scene) config.scene.enabled = false;
    if (live_view) config.live_view.enabled = true;
    if (rt_priority >= 0) {
      if (rt_priority == 1) throw std::invalid_argument("--rt-priority: expected 0 (off) or 2..98, got 1");
      config.rt_priority = rt_priority;
    }
    if (domain >= 0) {
      config.domain_id = domain;
    } else if (std::getenv("TREP_DOMAIN") != nullptr) {
      config.domain_id = trep::dds::domain_from_env(config.domain_id);
    }
    if (!qos_file.empty()) config.qos_file = std::filesystem::absolute(qos_file).string();
    if (!graph.empty()) {
      config.graph = graph;
    } else if (std::getenv("TREP_GRAPH") != nullptr && *std::getenv("TREP_GRAPH") != '\0') {
      config.graph = trep::dds::graph_from_env();
    }
    if (!config.hosts.empty()) {
      if (host.empty() || !config.hosts.count(host)) {
        std::vector<std::string> names;
        for (const auto& entry : config.hosts) names.push_back(entry.first);
        throw std::invalid_argument(fmt::format("{}: the graph is split across hosts {}: run one launcher on each with --host NAME{}",
                                                config_file, fmt::join(names, ", "),
                                                host.empty() ? "" : " ('" + host + "' is none of them)"));
      }
      // Every host's launcher must name the same graph: its own pid would not.
      if (config.graph.empty())
        throw std::invalid_argument(config_file + ": a graph split across hosts needs a graph id shared by its hosts (graph: or --graph)");
      config.host = host;
    } else if (!host.empty()) {
      throw std::invalid_argument("--host: " + config_file + " places no process on hosts (hosts:)");
    }
    if (!lockstep_transport.empty()) config.lockstep.transport = lockstep_transport;
    for (std::size_t i = 0; i < cpus.size(); ++i)
      if (std::find(cpus.begin(), cpus.begin() + static_cast<long>(i), cpus[i]) != cpus.begin() + static_cast<long>(i))
        throw std::invalid_argument(fmt::format("--cpus: CPU {} is listed twice", cpus[i]));
    if (!cpus.empty()) config.cpus = cpus;
    // A sweep's variant runs where its job pinned it (its launcher has the sweep's flags).
    if (!config.cpus.empty() && sweep_variant < 0) {
      try {
        trep::pin_to_cpus(config.cpus);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string(cpus.empty() ? config_file + ": cpus" : "--cpus") + ": " + e.what());
      }
      spdlog::info("the launch runs on CPU {}", fmt::join(config.cpus, ", "));
    }
    if (!cpus.empty()) config.cpus_of_placement.clear();
    for (const auto& [key, list] : config.cpus_of_placement) {
      try {
        trep::check_cpus(list);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(config_file + ": cpus." + key + ": " + e.what());
      }
    }
    if (!deployment.empty()) config.deployment = deployment;
    try {
      trep::deploy::check_deployment(config.deployment, config);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(deployment.empty() ? config_file + ": deployment" : "--deployment") + ": " +
                                  e.what());
    }
    if (config.graph.empty()) config.graph = "launch-" + std::to_string(getpid());
    if (secure) config.security.enabled = true;
    // Found by trying it: the graph never becomes ready (README "Two computers", 7).
    if (config.security.enabled && !config.discovery_server.host.empty())
      throw std::invalid_argument(fmt::format(
          "{}{}: discovery_server: a secure graph never becomes ready through Fast DDS 2.9.1's discovery server "
          "(README \"Two computers\"); use discovery_peers (deploy/multihost_secure.yaml)",
          secure ? "--secure with " : "", config_file));
    if (!security_dir.empty()) config.security.dir = std::filesystem::absolute(security_dir).string();
    try {
      trep::deploy::prepare_security(config.security, trep::source_path(""));
    } catch (const trep::deploy::RunInterrupted&) {
      return 130;
    }
    if (sweep_variant >= 0)
      return trep::experiment::run_sweep_variant(config, static_cast<std::size_t>(sweep_variant),
                                                 sweep_domain >= 0 ? sweep_domain : config.domain_id);
    if (config.sweep) {
      // Each variant's launcher: this launch's own flags (so the same config), plus which variant.
      std::vector<std::string> launcher_argv = {std::filesystem::canonical("/proc/self/exe").string()};
      launcher_argv.insert(launcher_argv.end(), argv + 1, argv + argc);
      return trep::experiment::run_sweep(config, jobs, launcher_argv);
    }
    const std::unique_ptr<trep::ChildProcess> discovery_server = trep::deploy::start_split_discovery(config);
    return trep::experiment::run_experiment(config);
  });
}
