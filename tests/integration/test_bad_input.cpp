// Bad input never crashes or hangs: one line naming the key, and a non-zero exit.
#include <gtest/gtest.h>

#include <signal.h>

#include <regex>
#include <thread>

#include "../support/programs.hpp"

using namespace trep::test_support;

namespace {

std::string model_with(const std::string& from, const std::string& to) {
  std::string text = read_file(source("model/trep_r.yaml"));
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("model file has no '" + from + "'");
  return text.replace(at, from.size(), to);
}

int lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

void expect_one_line_error(const ProgramResult& r, const std::string& needle) {
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

const std::vector<std::string> kPrograms = {"controller/trep_controller", "trajectory/trep_trajectory", "hw_bridge/trep_hw_bridge", "hw_bridge/trep_robot_emulator",
                                            "plant_sim/trep_plant_sim", "deploy/trep_launch",
                                            "logger/trep_logger", "tools/trep_log/trep-log", "tools/trep_topic/trep-topic"};

}  // namespace

TEST(BadInput, EveryProgramHasHelp) {
  for (const std::string& p : kPrograms) {
    const ProgramResult r = run_program({binary(p), "--help"});
    EXPECT_EQ(r.status, 0) << p;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << p;
  }
}

TEST(BadInput, NonFiniteModelNumberNamesTheKey) {
  TempDir dir;
  write_file(dir.file("model.yaml"), model_with("stiffness_n_m: 2450.0", "stiffness_n_m: .nan"));
  for (const char* p : {"controller/trep_controller", "plant_sim/trep_plant_sim", "trajectory/trep_trajectory"}) {
    expect_one_line_error(run_program({binary(p), "--model", dir.file("model.yaml")}),
                          "base.stiffness_n_m: expected a finite number, got '.nan'");
  }
}

TEST(BadInput, MissingAndMalformedModelKeys) {
  TempDir dir;
  write_file(dir.file("missing.yaml"), model_with("  damping_n_s_m: 5.2", ""));
  expect_one_line_error(run_program({binary("controller/trep_controller"), "--model", dir.file("missing.yaml")}),
                        "base.damping_n_s_m: missing key");
  write_file(dir.file("short.yaml"), model_with("tau_nm: [5.0, 3.0, 3.0]", "tau_nm: [5.0, 3.0]"));
  expect_one_line_error(run_program({binary("plant_sim/trep_plant_sim"), "--model", dir.file("short.yaml")}),
                        "limits.tau_nm: expected 3 numbers, got 2");
  write_file(dir.file("typo.yaml"), model_with("cart_mass_kg:", "cart_mass:"));
  expect_one_line_error(run_program({binary("plant_sim/trep_plant_sim"), "--model", dir.file("typo.yaml")}),
                        "base.cart_mass: unknown key");
  write_file(dir.file("broken.yaml"), "links: [\n");
  expect_one_line_error(run_program({binary("controller/trep_controller"), "--model", dir.file("broken.yaml")}),
                        "invalid YAML");
}

TEST(BadInput, UnknownControlLaw) {
  expect_one_line_error(run_program({binary("controller/trep_controller"), "--law", "foo"}),
                        "unknown control law 'foo' (known: pivs, pinv, pivs_velocity, pinv_velocity, scvs, pivs_sr)");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--law", "foo"}), "unknown control law 'foo'");
  TempDir dir;
  write_file(dir.file("deploy.yaml"), "runs:\n  - law: pivs\n  - law: scvz\n");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--config", dir.file("deploy.yaml")}),
                        "runs[1].law: unknown control law 'scvz'");
}

TEST(BadInput, DeployConfigErrors) {
  TempDir dir;
  write_file(dir.file("noruns.yaml"), "clock: lockstep\n");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--config", dir.file("noruns.yaml")}),
                        "runs: missing key");
  write_file(dir.file("clock.yaml"), "clock: sometimes\nruns: [{law: pivs}]\n");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--config", dir.file("clock.yaml")}),
                        "clock: expected lockstep or realtime, got 'sometimes'");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--no-logger"}),
                        "run 'pivs_sr' uses the friction identified from a log");
  write_file(dir.file("identified.yaml"), "runs: [{law: pivs_sr, friction: identified}]\n");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--config", dir.file("identified.yaml")}),
                        "runs[0].friction: 'identified' needs friction_identification.from_run");
  write_file(dir.file("logger.yaml"), "reliability: sometimes\n");
  expect_one_line_error(run_program({binary("logger/trep_logger"), "--config", dir.file("logger.yaml")}),
                        "reliability: expected reliable or best_effort, got 'sometimes'");
  write_file(dir.file("timeout.yaml"), "start_timeout_s: -1\nruns: [{law: pivs}]\n");
  expect_one_line_error(run_program({binary("deploy/trep_launch"), "--config", dir.file("timeout.yaml")}),
                        "start_timeout_s: must be in (0, 600], got -1");
}

TEST(BadInput, BadTrajectoryPlanAndDomain) {
  TempDir dir;
  write_file(dir.file("plan.yaml"), "segments:\n  - line: {to: [0.1, .inf], duration_s: 1}\n");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory"), "--plan", dir.file("plan.yaml")}),
                        "segments[0].line.to[1]: expected a finite number");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory")}, {{"TREP_DOMAIN", "abc"}}),
                        "TREP_DOMAIN: expected a domain id in 0..232, got 'abc'");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory")}, {{"TREP_DISCOVERY_PEERS", "10.0.0.1;robot"}}),
                        "TREP_DISCOVERY_PEERS: expected IPv4 addresses separated by ';', got '10.0.0.1;robot'");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory")},
                                    {{"TREP_DISCOVERY_PEERS", "10.0.0.1"}, {"ROS_DISCOVERY_SERVER", "10.0.0.1:11811"}}),
                        "ROS_DISCOVERY_SERVER and TREP_DISCOVERY_PEERS are both set");
}

// Ctrl-C while a program waits for its peers ends it at once and cleanly (exit 0), with nothing
// left behind; before, the controller waited out its 30 s start timeout. "At once" is within 2 s:
// quiet, each program ends ~150 ms after the signal; on a loaded machine Fast DDS's teardown took
// up to 1.9 s (trep_trajectory: 1.18 s in a CI run, 1.9 s at load 9.8).
TEST(BadInput, CtrlCWhileWaitingForPeersEndsAtOnce) {
  constexpr int kDomain = 91;
  DomainShmGuard shm{kDomain};
  const trep::ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(kDomain)}};
  const std::vector<std::vector<std::string>> programs = {
      {binary("controller/trep_controller")},
      {binary("plant_sim/trep_plant_sim")},
      {binary("plant_sim/trep_plant_sim"), "--clock", "realtime"},
      {binary("trajectory/trep_trajectory")},
      {binary("hw_bridge/trep_hw_bridge"), "--robot", "127.0.0.1:31964", "--bind", "127.0.0.1:31965"},
  };
  for (const auto& argv : programs) {
    TempDir dir;
    trep::ChildProcess p("program", argv, env, dir.file("out"), dir.file("err"));
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    ASSERT_TRUE(p.running()) << argv[0] << ": " << read_file(dir.file("err"));
    const auto t0 = std::chrono::steady_clock::now();
    p.send_signal(SIGINT);
    const auto status = p.wait_for(std::chrono::seconds(5));
    ASSERT_TRUE(status) << argv[0];
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(2000)) << argv[0];
    EXPECT_EQ(*status, 0) << argv[0] << ": " << read_file(dir.file("err"));
  }
  EXPECT_TRUE(processes_on_domain(kDomain).empty());
}

namespace {

// One bad input: argv with "{dir}" standing for the case's temp folder, the files written there
// first, and what the one line on stderr must say (the flag or the dotted key).
struct BadCase {
  std::vector<std::string> argv;
  std::vector<std::pair<std::string, std::string>> files;
  std::string needle;
};

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) text.replace(at, from.size(), to);
  return text;
}

// "Billion laughs": nine levels of ten aliases, 10^9 values if walked naively.
std::string alias_bomb() {
  std::string text = "l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    text += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) text += (k ? ", *l" : "*l") + std::to_string(i - 1);
    text += "]\n";
  }
  return text;
}

const std::string kGarbage("\x7f" "ELF\x02\x01\x01\x00\xff\xfe\x80{[:\x00\x13", 16);
const std::string kGarbageNoNul("\xff\xfe\x80\x81{[: &*\x13\x7f]]", 14);

std::vector<BadCase> bad_cases() {
  const std::string ctl = "controller/trep_controller", traj = "trajectory/trep_trajectory",
                    sim = "plant_sim/trep_plant_sim", launch = "deploy/trep_launch", logger = "logger/trep_logger",
                    tlog = "tools/trep_log/trep-log", bridge = "hw_bridge/trep_hw_bridge", emu = "hw_bridge/trep_robot_emulator";
  auto model = [](const std::string& from, const std::string& to) {
    return std::vector<std::pair<std::string, std::string>>{{"m.yaml", model_with(from, to)}};
  };
  auto file = [](const std::string& text) { return std::vector<std::pair<std::string, std::string>>{{"f.yaml", text}}; };
  const std::string device = read_file(source("hw_bridge/device.yaml"));
  const std::string emulator = read_file(source("hw_bridge/emulator.yaml"));
  return {
      // Flags: NaN, inf, out of range, wrong type, unknown.
      {{traj, "--radius", "-1"}, {}, "--radius: expected a finite number in [0.001, 0.5] m, got -1"},
      {{traj, "--radius", "nan"}, {}, "--radius: expected a finite number"},
      {{traj, "--radius", "10"}, {}, "--radius: expected a finite number"},
      {{traj, "--radius", "1e-300"}, {}, "--radius: expected a finite number"},
      {{traj, "--radius", "abc"}, {}, "--radius: expected a finite number"},
      {{traj, "--radius", "0.2"}, {}, "--radius: a circle of radius 0.2 m from the initial tip: the path reaches"},
      {{traj, "--duration", "nan"}, {}, "--duration: not an option of trep_trajectory"},
      {{launch, "--radius", "10"}, {}, "--radius: expected a finite number"},
      {{launch, "--radius", "0.2"}, {}, "--radius: a circle of radius 0.2 m"},
      {{launch, "--domain", "300"}, {}, "--domain: expected an integer in 0..232, got 300"},
      {{launch, "--rt-priority", "nan"}, {}, "--rt-priority: expected an integer"},
      {{ctl, "--start-timeout", "1e30"}, {}, "--start-timeout: expected a finite number in (0, 600] s, got 1e30"},
      {{ctl, "--start-timeout", "nan"}, {}, "--start-timeout: expected a finite number"},
      {{ctl, "--command-readers", "-1"}, {}, "--command-readers: expected an integer in 0..64, got -1"},
      {{ctl, "--peers", "trep_logger,,trep_launch"}, {}, "--peers: an empty name in 'trep_logger,,trep_launch'"},
      {{sim, "--peers", "trep_logger,trep_logger"}, {}, "--peers: 'trep_logger' is listed twice"},
      {{ctl, "--rt-priority", "abc"}, {}, "--rt-priority: expected an integer"},
      {{sim, "--duration", "nan"}, {}, "--duration: expected a finite number in (0, 86400] s, got nan"},
      {{sim, "--duration", "0"}, {}, "--duration: expected a finite number"},
      {{sim, "--duration", "1e30"}, {}, "--duration: expected a finite number"},
      {{sim, "--deadline-fraction", "nan"}, {}, "--deadline-fraction: expected a finite number in (0, 1], got nan"},
      {{sim, "--accuracy", "nan"}, {}, "--accuracy: expected a finite number"},
      {{sim, "--accuracy", "1"}, {}, "--accuracy: expected a finite number in [1e-12, 0.01], got 1"},
      {{sim, "--base-x0", "nan"}, {}, "--base-x0: expected a finite number"},
      {{sim, "--start-timeout", "inf"}, {}, "--start-timeout: expected a finite number"},
      {{sim, "--watchdog-periods", "5x"}, {}, "--watchdog-periods: expected an integer"},
      {{logger, "--chunk-ms", "nan"}, {}, "--chunk-ms: expected a finite number"},
      {{logger, "--chunk-bytes", "5"}, {}, "--chunk-bytes: expected an integer in 1024..1073741824, got 5"},
      {{logger, "--compression", "foo"}, {}, "--compression"},
      {{bridge, "--connect-timeout", "nan"}, {}, "--connect-timeout: expected a finite number"},
      {{bridge, "--settle", "-1"}, {}, "--settle: expected a finite number in [0, 60] s, got -1"},
      {{bridge, "--paced-receive-timeout", "inf"}, {}, "--paced-receive-timeout: expected a finite number"},
      {{emu, "--loss", "2"}, {}, "--loss: expected a finite number in [0, 1], got 2"},
      {{emu, "--delay-us", "nan"}, {}, "--delay-us: expected a finite number"},
      {{emu, "--duration", "inf"}, {}, "--duration: expected a finite number"},
      {{emu, "--port", "70000"}, {}, "--port: expected an integer in 0..65535, got 70000"},
      {{emu, "--initial-q-deg", "200,0,0"}, {}, "--initial-q-deg: joint 1 at 200 deg is outside its limits [0, 180] deg"},
      {{emu, "--initial-q-deg", "1,nan,3"}, {}, "--initial-q-deg: expected a finite number"},
      {{tlog, "info"}, {}, "FILE is required"},
      {{tlog, "info", "--bogus", "x"}, {}, "--bogus: not an option of trep-log"},
      {{tlog, "info", "{dir}/f.yaml"}, file(kGarbage), "f.yaml"},
      // Model keys: out of range, NaN, inf, wrong type, duplicate, outside the joint limits, unreachable.
      {{ctl, "--model", "{dir}/m.yaml"}, model("[139.6,", "[200.0,"), "initial_state.q_deg[0]: 200 deg is outside joint 1's limits"},
      {{sim, "--model", "{dir}/m.yaml"}, model("hold_s: 1.0 ", "hold_s: 1.0e12 "), "scenario.circle.hold_s: must be in [0, 600]"},
      {{traj, "--model", "{dir}/m.yaml"}, model("length_m: 0.200", "length_m: 1.0e12"), "links[0].length_m: must be in [0.01, 2]"},
      {{ctl, "--model", "{dir}/m.yaml"}, model("b_b: 20000.0", "b_b: 1e300"), "controller.b_b: must be in [0, 1000000], got 1e+300"},
      {{sim, "--model", "{dir}/m.yaml"}, model("control_period_s: 0.001", "control_period_s: 10"), "scenario.control_period_s: must be in"},
      {{traj, "--model", "{dir}/m.yaml"}, model("radius_m: 0.07", "radius_m: 1.0e9"), "scenario.circle.radius_m: must be in [0.001, 0.5]"},
      {{traj, "--model", "{dir}/m.yaml"}, model("radius_m: 0.07", "radius_m: 0.2"), "scenario.circle.radius_m: a circle of radius 0.2 m"},
      {{ctl, "--model", "{dir}/m.yaml"}, model("  cart_mass_kg: 4.0", "  cart_mass_kg: 4.0\n  cart_mass_kg: 5.0"), "base.cart_mass_kg: duplicate key"},
      {{sim, "--model", "{dir}/m.yaml"}, model("stiffness_n_m: 2450.0", "stiffness_n_m: [1, 2]"), "base.stiffness_n_m: expected a scalar value"},
      {{bridge, "--model", "{dir}/m.yaml"}, model("damping_n_s_m: 5.2", "damping_n_s_m: .inf"), "base.damping_n_s_m: expected a finite number"},
      {{emu, "--model", "{dir}/m.yaml"}, model("base_x_m: 0.0", "base_x_m: nan"), "initial_state.base_x_m: expected a finite number"},
      {{traj, "--model", "{dir}/m.yaml"}, model("  base_x_m: 0.0", ""), "initial_state.base_x_m: missing key"},
      // Whole files that are no configuration.
      {{ctl, "--model", "{dir}/f.yaml"}, file(""), "(top level): expected a mapping of keys, got an empty document"},
      {{sim, "--model", "{dir}/f.yaml"}, file(kGarbage), "f.yaml: holds NUL bytes"},
      {{traj, "--model", "{dir}/f.yaml"}, file(kGarbageNoNul), "f.yaml"},
      {{ctl, "--model", "{dir}/f.yaml"}, file(alias_bomb()), "more than 100000 values"},
      {{launch, "--config", "{dir}/f.yaml"}, file(alias_bomb()), "more than 100000 values"},
      {{launch, "--config", "{dir}/f.yaml"}, file(""), "(top level): expected a mapping of keys"},
      {{logger, "--config", "{dir}/f.yaml"}, file(kGarbage), "f.yaml: holds NUL bytes"},
      {{traj, "--plan", "{dir}/f.yaml"}, file(alias_bomb()), "more than 100000 values"},
      // Deploy, logger, plan, friction, device and emulator keys.
      {{launch, "--config", "{dir}/f.yaml"}, file("start_timeout_s: 1.0e300\nruns: [{law: pivs}]\n"), "start_timeout_s: must be in (0, 600], got 1e+300"},
      {{launch, "--config", "{dir}/f.yaml"}, file("run_timeout_s: .nan\nruns: [{law: pivs}]\n"), "run_timeout_s: expected a finite number"},
      {{launch, "--config", "{dir}/f.yaml"}, file("trajectory: {radius_m: 1.0e9}\nruns: [{law: pivs}]\n"), "trajectory.radius_m: must be in [0.001, 0.5]"},
      {{launch, "--config", "{dir}/f.yaml"}, file("trajectory: {radius_m: 0.2}\nruns: [{law: pivs}]\n"), "trajectory.radius_m: a circle of radius 0.2 m"},
      {{launch, "--config", "{dir}/f.yaml"}, file("runs: [{law: pivs}]\nruns: [{law: pinv}]\n"), "runs: duplicate key"},
      {{launch, "--config", "{dir}/f.yaml"}, file("domain_id: ten\nruns: [{law: pivs}]\n"), "domain_id: expected an integer, got 'ten'"},
      {{launch, "--config", "{dir}/f.yaml"}, file("runs: [{law: pivs, friction_scale: 1e9}]\n"), "runs[0].friction_scale: must be in (0, 10]"},
      {{launch, "--config", "{dir}/f.yaml"}, file("security: {protection: rot13}\nruns: [{law: pivs}]\n"), "security.protection: expected sign or encrypt, got 'rot13'"},
      {{launch, "--config", "{dir}/f.yaml"}, file("hosts: {a: [plant, plant], b: [logger, trajectory, controller]}\nruns: [{law: pivs}]\n"), "hosts.a[1]: 'plant' is placed on a already"},
      {{launch, "--config", "{dir}/f.yaml"}, file("hosts: {a: [plant, router]}\nruns: [{law: pivs}]\n"), "hosts.a[1]: expected logger, trajectory, controller or plant, got 'router'"},
      {{launch, "--config", "{dir}/f.yaml"}, file("hosts: {a: [plant]}\nruns: [{law: pivs}]\n"), "hosts: 'logger' is on no host"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant, logger, trajectory, controller]}\ndiscovery_server: {host: a, address: 10.0.0.300}\nruns: [{law: pivs}]\n"), "discovery_server.address: expected an IPv4 address"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_peers: {a: 10.0.0.1}\nruns: [{law: pivs}]\n"), "discovery_peers: host 'b' has no address"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_peers: {a: 10.0.0.1, b: 10.0.0.1}\nruns: [{law: pivs}]\n"), "discovery_peers.b: the address of a too"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_peers: {a: 10.0.0.1, c: 10.0.0.3}\nruns: [{law: pivs}]\n"), "discovery_peers.c: not a host of hosts:"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_peers: {a: robot.lab, b: 10.0.0.2}\nruns: [{law: pivs}]\n"), "discovery_peers.a: expected an IPv4 address"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_server: {host: a, address: 10.0.0.1}\ndiscovery_peers: {a: 10.0.0.1, b: 10.0.0.2}\nruns: [{law: pivs}]\n"), "discovery_peers: a split graph finds its peers either through discovery_server or by discovery_peers, not both"},
      {{launch, "--config", "{dir}/f.yaml"}, file("discovery_peers: {a: 10.0.0.1}\nruns: [{law: pivs}]\n"), "discovery_peers: needs hosts:"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a", "--secure"}, file("graph: g\nhosts: {a: [plant], b: [logger, trajectory, controller]}\ndiscovery_server: {host: a, address: 10.0.0.1}\nruns: [{law: pivs}]\n"), "discovery_server: a secure graph never becomes ready through Fast DDS 2.9.1's discovery server"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "b"}, file("graph: g\nhosts: {a: [plant, logger, trajectory, controller]}\nruns: [{law: pivs}]\n"), "run one launcher on each with --host NAME ('b' is none of them)"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("hosts: {a: [plant, logger, trajectory, controller]}\nruns: [{law: pivs}]\n"), "needs a graph id shared by its hosts"},
      {{launch, "--config", "{dir}/f.yaml", "--host", "a"}, file("runs: [{law: pivs}]\n"), "--host: "},
      {{logger, "--config", "{dir}/f.yaml"}, file("chunk_duration_ms: .nan\n"), "chunk_duration_ms: expected a finite number"},
      {{logger, "--config", "{dir}/f.yaml"}, file("chunk_size_bytes: 12\n"), "chunk_size_bytes: must be an integer in [1024, 1073741824], got 12"},
      {{logger, "--config", "{dir}/f.yaml"}, file("compression: zstd\ncompression: lz4\n"), "compression: duplicate key"},
      {{traj, "--plan", "{dir}/f.yaml"}, file("segments:\n  - hold: {duration_s: 1, duration_s: 2}\n"), "segments[0].hold.duration_s: duplicate key"},
      {{traj, "--plan", "{dir}/f.yaml"}, file("segments:\n  - line: {to: [5.0, 0.0], duration_s: 1}\n"), "beyond the arm's reach"},
      {{ctl, "--friction", "{dir}/f.yaml"}, file("viscous_n_m_s_rad: [0.1, 300, 0.1]\n"), "viscous_n_m_s_rad[1]: must be in [0, 10], got 300"},
      {{bridge, "--device", "{dir}/f.yaml"}, file(replace_all(device, "  samples: 500", "  samples: 500\n  samples: 5")), "tare.samples: duplicate key"},
      {{bridge, "--device", "{dir}/f.yaml"}, file(replace_all(device, "watchdog_periods: 10", "watchdog_periods: nan")), "transport.watchdog_periods: expected an integer"},
      {{emu, "--device", "{dir}/f.yaml"}, file(replace_all(device, "base_x_max_m: 0.008", "base_x_max_m: 8")), "limits.base_x_max_m: must be in (0, 0.05], got 8"},
      {{emu, "--config", "{dir}/f.yaml"}, file(replace_all(emulator, "loss_probability: 0", "loss_probability: 2")), "transport.loss_probability: must be in [0, 1], got 2"},
      {{emu, "--config", "{dir}/f.yaml"}, file(alias_bomb()), "more than 100000 values"},
  };
}

}  // namespace

// Every case of the corpus: exit 2, exactly one line on stderr naming the flag or key, within a
// few seconds, and nothing left behind (a case that wrongly got as far as DDS uses domain 93).
TEST(BadInput, CorpusEveryCaseIsOneLineAndExit2) {
  constexpr int kDomain = 93;
  DomainShmGuard shm{kDomain};
  const trep::ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(kDomain)}};
  for (const BadCase& c : bad_cases()) {
    TempDir dir;
    for (const auto& [name, text] : c.files) write_file(dir.file(name), text);
    std::vector<std::string> argv;
    for (const std::string& a : c.argv) argv.push_back(replace_all(a, "{dir}", dir.path()));
    argv[0] = binary(argv[0]);
    std::string shown;
    for (const std::string& a : c.argv) shown += a + " ";
    const auto t0 = std::chrono::steady_clock::now();
    const ProgramResult r = run_program(argv, env, std::chrono::seconds(10));
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5)) << shown;
    EXPECT_EQ(r.status, 2) << shown << ": " << r.err;
    EXPECT_EQ(lines(r.err), 1) << shown << ": " << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << shown << ": " << r.err;
  }
  EXPECT_TRUE(processes_on_domain(kDomain).empty());
}

// The trajectory alone, with no plant: its wait for the first state is bounded, and says so.
TEST(BadInput, TrajectoryWaitForTheFirstStateIsBounded) {
  const auto t0 = std::chrono::steady_clock::now();
  const ProgramResult r = run_program({binary("trajectory/trep_trajectory"), "--domain", "94", "--start-timeout", "0.5"},
                                      {{"TREP_DOMAIN", "94"}}, std::chrono::seconds(20));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("no plant state on trep/plant/state within 0.5 s (--start-timeout)"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}
