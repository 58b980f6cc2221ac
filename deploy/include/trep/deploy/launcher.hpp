#pragma once
// The deploy config: which processes make the graph (the plant swapped at deploy time), where
// they talk (domain, graph id, QoS), and the runs the experiment runner makes of it.
#include <map>
#include <optional>
#include <string>
#include <vector>


namespace trep::deploy {

struct RunSpec {
  std::string law;
  std::string clock;           // "" the config's; lockstep or realtime for this run (run_clock())
  std::string name;            // key in metrics.json and the log's file name (default: the law)
  std::string friction;        // pivs_sr's friction model: "" none (DLS fallback), "identified", or a YAML file
  double friction_scale = 1.0; // the model's coefficients scaled (robustness runs)
  bool allow_safe_stop = false; // a plant that ends this run in its safe stop (exit 3) is a result, not a failure
};

// The hardware path (plant: hw): the bridge, and the emulated robot in place of TREP-R.
struct HwConfig {
  std::string device_file;            // the bridge's (and the emulator's) device YAML
  bool emulator = true;               // start trep_robot_emulator (the launcher's --device emulator)
  std::string emulator_config;        // its YAML (noise, offsets, delay, loss)
  std::vector<double> emulator_initial_q_deg;  // empty: the model's initial posture
  double paced_timeout_s = 5;         // lockstep: the paced emulator waits this long for each answer
  std::string robot, bind;            // without the emulator: endpoints ("" the device file's)
};

// DDS Security for the whole graph (the launcher's --secure): every process joins with its role's
// identity from `dir`, which deploy/security/make_security.sh makes or refreshes at launch.
struct SecurityConfig {
  bool enabled = false;
  std::string dir;                    // default <repo>/out/security
  std::string protection = "sign";    // command and state: sign, or encrypt
};

// Fast DDS's Discovery Server (fast-discovery-server): discovery without multicast, for a graph
// split across hosts. The launcher of `host` starts it; every process is its client.
struct DiscoveryServerConfig {
  std::string host;       // "" none
  std::string address;    // IPv4 the server listens on, reachable from every host
  int port = 11811;
  std::string locator() const { return address + ":" + std::to_string(port); }
};

// The live view (trep_live_view, the launcher's --live-view): the graph in Foxglove over its
// WebSocket protocol, started with the logger (on the logger's host) and stopped with the graph.
struct LiveViewConfig {
  bool enabled = false;
  std::string address = "127.0.0.1";  // loopback: this machine only
  int port = 8765;
};

// The scene (trep_scene): the robot as a Foxglove 3D scene on trep/viz/scene, recorded by the
// logger and forwarded by the live view; started with the logger (on its host), one update per
// `every` plant states. A sweep runs without it.
// `lockstep:`, of lockstep runs only (real-time runs keep a reliable loop and never resend).
struct LockstepConfig {
  // The loop's readers: reliable, or best_effort with resend by seq (topics::LoopTransport).
  std::string transport = "reliable";
  std::optional<double> resend_after_s;  // else the plant's default for the transport
  // Test: the plant loses one state and one answer in every N periods on purpose (0: off).
  long lose_every = 0;
};

struct SceneConfig {
  bool enabled = true;  // with the logger
  int every = 20;       // 50 Hz of plant time at 1 kHz
};

// The placement keys of the process table: what `hosts:` places (plant: the plant process and
// the emulator of the hardware path).
inline const std::vector<std::string> kPlacementKeys = {"logger", "trajectory", "controller", "plant"};

// A sweep (`sweep:` in place of `runs:`): every combination of its lists is one variant, a run in a
// graph of its own; the experiment runs them side by side (trep/experiment/sweep.hpp).
struct SweepSpec {
  std::vector<std::string> laws;
  std::vector<double> radii_m;          // empty: the config's circle (trajectory.radius_m or the model's)
  std::vector<double> friction_scales;  // empty: 1; varies only the laws that feed forward a friction model
  std::string friction;                 // that friction model's YAML file; "" none (pivs_sr's DLS fallback)
};

// How the graph's processes are deployed (`deployment:`, the launcher's --deployment): one process
// each (the default), or the logger, trajectory, controller and simulated plant as components of
// one container process (deploy/composed), over the same topics.
inline constexpr const char* kDeploymentProcesses = "processes";
inline constexpr const char* kDeploymentComposed = "composed";
// Throws std::invalid_argument saying why `deployment` does not fit the config's graph.
void check_deployment(const std::string& deployment, const struct LaunchConfig& config);

struct LaunchConfig {
  std::string deployment = kDeploymentProcesses;
  std::string model_file;
  std::string qos_file;
  int domain_id = 0;
  std::string graph;  // the graph id (DDS partition trep.<graph>); empty: one of this launch's own
  std::string clock = "lockstep";
  LockstepConfig lockstep;
  // Every process of the launch (the launcher too) on these CPUs (`cpus: [..]`, --cpus); a sweep
  // spreads its jobs over them. Empty: wherever the launcher was allowed.
  std::vector<int> cpus;
  // Or by placement key (`cpus: {logger: [1], plant: [0], ...}`): each process on its own CPUs,
  // a key not named (and the launcher) wherever the launcher was allowed.
  std::map<std::string, std::vector<int>> cpus_of_placement;
  int rt_priority = 80;  // real-time runs: SCHED_FIFO of the plant (controller one below, emulator one above); 0 off
  std::string plant = "sim";         // a PlantProcess key
  HwConfig hw;
  SecurityConfig security;
  // A graph split across hosts: host name -> the placement keys it runs (each key on one host).
  // One launcher per host (`host`, its --host) starts that host's processes and supervises the
  // others through trep/lifecycle. Empty: the whole graph here.
  std::map<std::string, std::vector<std::string>> hosts;
  std::string host;
  DiscoveryServerConfig discovery_server;
  // Or no server (`discovery_peers`): host name -> its IPv4 address, for every host; each
  // participant announces itself by unicast to them all (SIMPLE discovery, no multicast).
  std::map<std::string, std::string> discovery_peers;
  std::string output_dir;
  double start_timeout_s = 30;
  double run_timeout_s = 600;
  std::optional<double> radius_m;
  std::string plan_file;
  std::vector<RunSpec> runs;          // empty when `sweep` holds the runs
  std::optional<SweepSpec> sweep;
  bool logger = true;       // record each run to <output_dir>/<law>.mcap and take the metrics from it
  std::string logger_config;
  LiveViewConfig live_view;
  SceneConfig scene;
  bool plots = true;        // the Fig. 6 panels from the logs
  std::vector<std::string> plot_runs;  // which runs the panels overlay (empty: all)
  std::string identify_friction_from;  // run whose log gives <output_dir>/friction.yaml (needs the logger)
  std::string bin_dir;      // where the process executables live (build tree)
  std::string process_log_dir;  // each process's stdout and stderr into <dir>/<process>.log; "" the launcher's own
};

// The plant processes a deploy can choose (`plant:`): the same topics, swapped at deploy time.
struct PlantProcess {
  const char* key;         // deploy config value
  const char* name;        // process name in the launcher's messages
  const char* executable;  // under the build tree
  bool hardware;           // the bridge: device flags, and the emulator if configured
};
// Throws std::invalid_argument naming the known keys.
const PlantProcess& plant_process(const std::string& key);
std::string plant_keys();  // "sim" etc., for messages

// The clock `run` runs on: its own, else the config's.
inline const std::string& run_clock(const LaunchConfig& config, const RunSpec& run) {
  return run.clock.empty() ? config.clock : run.clock;
}

// Reads and validates a deploy YAML; relative paths resolve against `root`. Throws ConfigError.
LaunchConfig load_launch_config(const std::string& path, const std::string& root);

}  // namespace trep::deploy
