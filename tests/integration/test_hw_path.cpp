// The hardware path: trep_hw_bridge behind the plant seam, speaking the device protocol to
// trep_robot_emulator in place of TREP-R. Real processes on real DDS and UDP on loopback; each test
// has its own domain, and the launcher's emulator ports follow it (31000 + 4 domain).
#include <gtest/gtest.h>
#include <signal.h>
#include <trepPubSubTypes.h>

#include <nlohmann/json.hpp>
#include <atomic>
#include <functional>
#include <iostream>
#include <mutex>
#include <regex>
#include <thread>

#include "../hw_bridge/emulator_bridge.hpp"
#include "../support/machine_floor.hpp"
#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/hw_bridge/device_config.hpp"

using namespace trep::test_support;
using nlohmann::json;
using trep::ChildProcess;
using trep::hw_bridge::emulator_test::Log;
using trep::hw_bridge::emulator_test::parse_log;

namespace {

constexpr int kDomainScenario = 82;
constexpr int kDomainControllerKilled = 83;
constexpr int kDomainBridgeKilled = 84;
constexpr int kDomainSilent = 85;
constexpr int kDomainEstop = 86;
constexpr int kDomainJointLimit = 87;
constexpr int kDomainTorqueRefused = 88;
constexpr int kDomainHoming = 90;
constexpr int kDomainCtrlC = 92;
constexpr int kWatchdogPeriods = 10;  // the bridge's (driver's) and the emulated robot's

std::string endpoint(int port) { return "127.0.0.1:" + std::to_string(port); }
int robot_port(int domain) { return trep::hw_bridge::emulated_robot_endpoint(domain).port; }

// trajectory, controller, emulator and bridge started by the test itself, so that it can kill or
// stop any one of them; every file in a temp folder.
class HwGraph {
 public:
  HwGraph(int domain, const std::string& law, const std::string& clock, std::vector<std::string> bridge_extra = {},
          std::vector<std::string> emulator_extra = {})
      : domain_(domain), shm_{domain} {
    const ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(domain)}};
    const int rp = robot_port(domain);
    trajectory_ = start("trajectory", {binary("trajectory/trep_trajectory")}, env);
    std::vector<std::string> controller = {binary("controller/trep_controller"), "--law", law};
    // Scheduled as the launcher schedules a real-time run's controller: one below the bridge.
    if (clock == "realtime") controller.insert(controller.end(), {"--rt-priority", "79"});
    controller_ = start("controller", controller, env);
    std::vector<std::string> emulator = {binary("hw_bridge/trep_robot_emulator"), "--bridge", endpoint(rp + 1), "--port",
                                         std::to_string(rp), "--log", dir_.file("emulator.csv")};
    if (clock == "lockstep") emulator.insert(emulator.end(), {"--paced", "--paced-timeout", "10"});
    emulator.insert(emulator.end(), emulator_extra.begin(), emulator_extra.end());
    emulator_ = start("emulator", emulator, env);
    std::vector<std::string> bridge = {binary("hw_bridge/trep_hw_bridge"), "--clock", clock, "--robot", endpoint(rp),
                                       "--bind", endpoint(rp + 1), "--expect-readers", "2",
                                       "--watchdog-periods", std::to_string(kWatchdogPeriods)};
    bridge.insert(bridge.end(), bridge_extra.begin(), bridge_extra.end());
    bridge_ = start("bridge", bridge, env);
  }
  ~HwGraph() {
    for (auto* p : {&bridge_, &emulator_, &controller_, &trajectory_})
      if (*p) (*p)->stop();
    EXPECT_TRUE(processes_on_domain(domain_).empty());
  }

  // Waits until the bridge's stderr shows `text` (20 s at most).
  bool wait_for_bridge(const std::string& text) {
    for (int i = 0; i < 800; ++i) {
      if (bridge_err().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return false;
  }
  std::string bridge_err() const { return read_file(dir_.file("bridge.err")); }
  Log emulator_log() const { return parse_log(read_file(dir_.file("emulator.csv"))); }
  ChildProcess& bridge() { return *bridge_; }
  ChildProcess& emulator() { return *emulator_; }
  ChildProcess& controller() { return *controller_; }

 private:
  std::unique_ptr<ChildProcess> start(const std::string& name, std::vector<std::string> argv, const ChildProcess::Env& env) {
    if (name != "emulator") argv.insert(argv.begin() + 1, {"--domain", std::to_string(domain_)});
    return std::make_unique<ChildProcess>(name, argv, env, dir_.file(name + ".out"), dir_.file(name + ".err"));
  }

  int domain_;
  DomainShmGuard shm_;
  TempDir dir_;
  std::unique_ptr<ChildProcess> trajectory_, controller_, emulator_, bridge_;
};

// Rows of the emulator's log from the first one the run commanded (after homing and settling).
std::size_t first_enabled_row(const Log& log) {
  for (std::size_t r = 0; r < log.rows.size(); ++r)
    if (log.at(r, "enable_bits") == 7 && log.vec(r, "dq_ref").norm() > 0) return r;
  return log.rows.size();
}

// A real-time graph on `domain` in which, `after` into the run, `kill` strikes (and waits for what
// it needs). On a loaded 2-core machine a stall before the kill can stop the run first (a safety
// doing its job, but not the one under test): such an attempt is inconclusive and runs again, at
// most three times. The conclusive attempt's graph; none after a failed expectation; or, when
// every attempt was inconclusive while the machine itself stalled (MachineFloor), why to skip.
struct KillOutcome {
  std::unique_ptr<HwGraph> graph;
  std::string skip;
};
KillOutcome kill_mid_run(int domain, std::chrono::milliseconds after, const std::function<void(HwGraph&)>& kill) {
  constexpr int kAttempts = 3;
  std::string stalls;  // of the inconclusive attempts
  int stalled_attempts = 0;
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    TempDir floor_dir("trep_floor");
    MachineFloor floor(floor_dir);
    auto graph = std::make_unique<HwGraph>(domain, "pivs_velocity", "realtime");
    if (!graph->wait_for_bridge("bridge running")) {
      ADD_FAILURE() << graph->bridge_err();
      return {};
    }
    std::this_thread::sleep_for(after);
    const bool stopped_before = graph->bridge_err().find("bridge fault") != std::string::npos;
    kill(*graph);
    if (::testing::Test::HasFailure()) return {};
    if (!stopped_before) return {std::move(graph), ""};
    if (const std::string stalled = floor.stalled(); !stalled.empty()) {
      ++stalled_attempts;
      stalls += (stalls.empty() ? "" : "; ") + stalled;
    }
    std::cerr << "attempt " << attempt << " inconclusive: the run stopped before the kill\n" << graph->bridge_err();
  }
  if (stalled_attempts == kAttempts) return {nullptr, "every attempt stopped before the kill: " + stalls};
  ADD_FAILURE() << "every attempt stopped before the kill" << (stalls.empty() ? "" : " (" + stalls + ")");
  return {};
}

}  // namespace

// The main job's hardware runs, lockstep (the emulator paced by the bridge's answers): PIVS through
// the robot's rate servo tracks the circle and damps the hold; b_b = 0 rings the base up until the
// bridge's base limit stops the arm.
TEST(HwPath, PivsVelocityThroughTheBridgeAndTheEmulator) {
  DomainShmGuard shm{kDomainScenario};
  TempDir out;
  const ProgramResult r = run_program({binary("deploy/trep_launch"), "--config", source("deploy/hw_emulator.yaml"),
                                       "--bin-dir", TREP_BINARY_DIR, "--out", out.path(), "--domain",
                                       std::to_string(kDomainScenario), "--clock", "lockstep", "--no-plots"},
                                      {}, std::chrono::seconds(300));
  ASSERT_EQ(r.status, 0) << r.err;
  const json metrics = json::parse(read_file(out.file("metrics.json")));
  const json& pivs = metrics.at("pivs_velocity");
  const json& pinv = metrics.at("pinv_velocity");
  EXPECT_LE(pivs.at("max_tip_error_m").get<double>(), 1e-3);
  EXPECT_FALSE(pivs.contains("safe_stop_t_s")) << "PIVS completes the circle";
  EXPECT_LE(pivs.at("hold_rms_base_x_m").get<double>(), pinv.at("hold_rms_base_x_m").get<double>() / 3);
  EXPECT_EQ(pivs.at("samples").get<int>(), 4000);
  // The base limit (8 mm, device.yaml) stopped b_b = 0 before the end of the circle, and the arm with it.
  ASSERT_TRUE(pinv.contains("safe_stop_t_s")) << pinv.dump();
  EXPECT_LT(pinv.at("safe_stop_t_s").get<double>(), 3.0);
  EXPECT_LE(pinv.at("max_abs_base_x_m").get<double>(), 0.0095) << "stopped just past the limit";
  const Log log = parse_log(read_file(out.file("pinv_velocity_emulator.csv")));
  const std::size_t start = first_enabled_row(log);
  const double stop_s = pinv.at("safe_stop_t_s").get<double>();
  std::size_t disabled = 0, after_stop = 0;
  for (std::size_t row = start; row < log.rows.size(); ++row) {
    const double t = (log.at(row, "robot_time_ns") - log.at(start, "robot_time_ns")) * 1e-9;
    if (t < stop_s + 0.005) continue;
    ++after_stop;
    if (log.at(row, "enable_bits") == 0 && log.vec(row, "dq_ref").isZero()) ++disabled;
  }
  EXPECT_GT(after_stop, 500u);
  EXPECT_EQ(disabled, after_stop) << "zero rate and amplifiers off from the stop on";
  EXPECT_NE(r.out.find("the plant held its safe stop from t = "), std::string::npos) << r.out;
  EXPECT_TRUE(processes_on_domain(kDomainScenario).empty());
}

// Kill -9 the controller mid-run (real time): the bridge holds its last command for at most the
// watchdog's periods, then the robot gets zero rate with its amplifiers off; the bridge says so.
TEST(HwPath, ControllerKilledTheWatchdogStopsTheRobot) {
  KillOutcome outcome =
      kill_mid_run(kDomainControllerKilled, std::chrono::milliseconds(1000), [](HwGraph& g) {
        g.controller().send_signal(SIGKILL);
        const auto status = g.bridge().wait_for(std::chrono::seconds(20));
        ASSERT_TRUE(status) << "the bridge finishes the run on its own\n" << g.bridge_err();
        EXPECT_EQ(*status, 3) << g.bridge_err();
      });
  if (!outcome.skip.empty()) GTEST_SKIP() << outcome.skip;
  ASSERT_TRUE(outcome.graph);
  HwGraph& g = *outcome.graph;
  EXPECT_NE(g.bridge_err().find("safe stop: the driver's watchdog"), std::string::npos) << g.bridge_err();
  g.emulator().stop();

  const Log log = g.emulator_log();
  const std::size_t start = first_enabled_row(log);
  ASSERT_LT(start + 500, log.rows.size());
  // While the controller answered, every period's rate was new; then one command held, then the stop.
  std::size_t first_stop = log.rows.size();
  for (std::size_t row = start; row < log.rows.size(); ++row)
    if (log.at(row, "enable_bits") == 0) {
      first_stop = row;
      break;
    }
  ASSERT_LT(first_stop, log.rows.size()) << "the robot was never disabled";
  std::size_t held = 1;
  while (held < first_stop - start && log.vec(first_stop - held - 1, "dq_ref") == log.vec(first_stop - 1, "dq_ref")) ++held;
  EXPECT_GE(held, 2u) << "the stop came before the controller died?";
  // In the bridge's periods (the sensor packet each applied command answered): the stop answers a
  // packet at most watchdog_periods + 1 after the controller's last answer...
  const std::size_t last_fresh = first_stop - held;
  EXPECT_LE(log.at(first_stop, "answers_seq") - log.at(last_fresh, "answers_seq"), kWatchdogPeriods + 1)
      << "the last command was held too long";
  // ...and the robot applied it within two periods of that packet (one of transport, one of jitter).
  EXPECT_LE(log.at(first_stop, "seq") - log.at(first_stop, "answers_seq"), 2);
  for (std::size_t row = first_stop; row < log.rows.size(); ++row) {
    ASSERT_EQ(log.at(row, "enable_bits"), 0) << "latched, row " << row;
    ASSERT_TRUE(log.vec(row, "dq_ref").isZero()) << "row " << row;
  }
}

// Kill -9 the bridge: the robot stops itself within its own watchdog.
TEST(HwPath, BridgeKilledTheRobotStopsItself) {
  KillOutcome outcome =
      kill_mid_run(kDomainBridgeKilled, std::chrono::milliseconds(800), [](HwGraph& g) {
        g.bridge().send_signal(SIGKILL);
        ASSERT_TRUE(g.bridge().wait_for(std::chrono::seconds(5)));
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        g.emulator().stop();
      });
  if (!outcome.skip.empty()) GTEST_SKIP() << outcome.skip;
  ASSERT_TRUE(outcome.graph);
  HwGraph& g = *outcome.graph;
  const Log log = g.emulator_log();
  std::size_t last_command = 0;
  for (std::size_t row = 0; row < log.rows.size(); ++row)
    if (log.at(row, "enable_bits") == 7 && log.vec(row, "dq_ref").norm() > 0) last_command = row;
  ASSERT_GT(last_command, 0u);
  std::size_t tripped = log.rows.size();
  for (std::size_t row = last_command; row < log.rows.size(); ++row)
    if (log.at(row, "watchdog_tripped") == 1) {
      tripped = row;
      break;
    }
  ASSERT_LT(tripped, log.rows.size()) << "the robot's watchdog never tripped";
  EXPECT_LE(tripped - last_command, static_cast<std::size_t>(kWatchdogPeriods + 1));
  for (std::size_t row = tripped; row < log.rows.size(); ++row) ASSERT_TRUE(log.vec(row, "dq_ref").isZero()) << row;
}

// The robot goes silent (its process stopped, not dead): the bridge faults within its receive
// timeout and exits non-zero, and the launcher names it.
TEST(HwPath, SilentRobotIsAFaultNotAHang) {
  DomainShmGuard shm{kDomainSilent};
  BackgroundLaunch launch(kDomainSilent, {"--law", "pivs_velocity", "--clock", "realtime", "--no-logger", "--no-plots"},
                          source("deploy/hw_emulator.yaml"));
  const pid_t bridge = wait_for_process(kDomainSilent, "trep_hw_bridge");
  const pid_t emulator = wait_for_process(kDomainSilent, "trep_robot_emul");  // comm: 15 characters
  ASSERT_GT(bridge, 0);
  ASSERT_GT(emulator, 0);
  // Running: past tare, homing and settling (about 1 s).
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const auto t0 = std::chrono::steady_clock::now();
  kill(emulator, SIGSTOP);
  const auto status = launch.launcher.wait_for(std::chrono::seconds(20));
  kill(emulator, SIGCONT);
  ASSERT_TRUE(status);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(8));
  EXPECT_NE(*status, 0);
  const std::string err = launch.err();
  EXPECT_NE(err.find("the robot went silent"), std::string::npos) << err;
  EXPECT_NE(err.find("process 'hw_bridge' ended unexpectedly (exit code 3)"), std::string::npos) << err;
}

namespace {
// A DDS peer of the test: sends e-stops, watches trep/bridge/status.
class BridgeOperator {
 public:
  explicit BridgeOperator(int domain)
      : participant_("test_operator", trep::dds::DdsOptions{domain, trep::dds::default_qos_file()}),
        estop_(participant_, trep::dds::kBridgeEstopTopic, trep::dds::kLatchedWriterProfile),
        status_(participant_, trep::dds::kBridgeStatusTopic, trep::dds::kLatchedReaderProfile,
                [this](const trep::BridgeStatus& s, const auto&) {
                  std::lock_guard<std::mutex> lock(mutex_);
                  states_.push_back(s.state());
                  reasons_.push_back(s.reason());
                }) {}
  void send(bool stop, bool reset) {
    trep::EStop m;
    m.stop(stop);
    m.reset(reset);
    m.source("test");
    ASSERT_TRUE(estop_.wait_for_readers(1, std::chrono::seconds(20)));
    ASSERT_TRUE(estop_.write(m));
  }
  bool wait_for(trep::BridgeState state, const std::string& reason_part,
                std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
    for (int i = 0; i <= timeout.count() / 25; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (std::size_t k = 0; k < states_.size(); ++k)
          if (states_[k] == state && reasons_[k].find(reason_part) != std::string::npos) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return false;
  }

 private:
  std::mutex mutex_;
  std::vector<trep::BridgeState> states_;
  std::vector<std::string> reasons_;
  trep::dds::Participant participant_;
  trep::dds::Writer<trep::EStop, trep::EStopPubSubType> estop_;
  trep::dds::Reader<trep::BridgeStatus, trep::BridgeStatusPubSubType> status_;
};
}  // namespace

// An e-stop on trep/bridge/estop stops the robot (zero rate, amplifiers off) and latches: the
// robot's own input pressed and released changes nothing, only a reset clears the bridge's latch,
// and the run stays stopped.
TEST(HwPath, EstopLatchesUntilReset) {
  HwGraph g(kDomainEstop, "pivs_velocity", "lockstep");
  BridgeOperator op(kDomainEstop);
  ASSERT_TRUE(op.wait_for(trep::BRIDGE_RUNNING, "")) << g.bridge_err();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  op.send(true, false);
  ASSERT_TRUE(op.wait_for(trep::BRIDGE_ESTOP, "e-stop requested")) << g.bridge_err();
  // The robot's own e-stop, pressed and released, while the bridge is latched.
  g.emulator().send_signal(SIGUSR1);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  g.emulator().send_signal(SIGUSR2);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(op.wait_for(trep::BRIDGE_READY, "e-stop reset", std::chrono::milliseconds(0))) << "no reset was sent";
  op.send(false, true);
  EXPECT_TRUE(op.wait_for(trep::BRIDGE_READY, "e-stop reset by test")) << g.bridge_err();
  const auto status = g.bridge().wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(status);
  EXPECT_EQ(*status, 3) << "the run ended in the safe stop\n" << g.bridge_err();
  g.emulator().stop();
  const Log log = g.emulator_log();
  const std::size_t start = first_enabled_row(log);
  std::size_t first_stop = log.rows.size();
  for (std::size_t row = start; row < log.rows.size(); ++row)
    if (log.at(row, "enable_bits") == 0) {
      first_stop = row;
      break;
    }
  ASSERT_LT(first_stop, log.rows.size());
  EXPECT_GT(first_stop - start, 200u) << "it moved before the e-stop";
  for (std::size_t row = first_stop; row < log.rows.size(); ++row)
    ASSERT_EQ(log.at(row, "enable_bits"), 0) << "nothing moves after the e-stop, reset or not; row " << row;
}

// A joint leaving its limits (device file) stops the arm.
TEST(HwPath, JointLimitStopsTheArm) {
  TempDir dir;
  std::string device = read_file(source("hw_bridge/device.yaml"));
  // q1 starts at 139.6 deg and the circle turns it toward 90 deg: a 135 deg floor is crossed early.
  device = std::regex_replace(device, std::regex("  base_x_max_m: 0.008 [^\n]*"),
                              "  base_x_max_m: 0.008\n  q_min_deg: [135.0, -150.0, -150.0]\n  q_max_deg: [180.0, 150.0, 150.0]");
  write_file(dir.file("device.yaml"), device);
  // Only the bridge knows the narrow limit: the robot's own (the model's) would block the joint first.
  HwGraph g(kDomainJointLimit, "pivs_velocity", "lockstep", {"--device", dir.file("device.yaml")});
  const auto status = g.bridge().wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(status);
  EXPECT_EQ(*status, 3) << g.bridge_err();
  EXPECT_NE(g.bridge_err().find("limit: joint 1 at 13"), std::string::npos) << g.bridge_err();
  g.emulator().stop();
  const Log log = g.emulator_log();
  double q1_min_deg = 180;
  for (std::size_t row = 0; row < log.rows.size(); ++row) q1_min_deg = std::min(q1_min_deg, log.at(row, "q0") * 180 / M_PI);
  EXPECT_GT(q1_min_deg, 134.0) << "stopped within a degree of the limit";
}

// The robot takes joint rates only: a torque law is refused with one clear error and a safe stop.
TEST(HwPath, TorqueCommandsAreRefused) {
  HwGraph g(kDomainTorqueRefused, "pivs", "lockstep");
  const auto status = g.bridge().wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(status);
  EXPECT_EQ(*status, 3);
  const std::string err = g.bridge_err();
  EXPECT_NE(err.find("refused a torque command (the robot takes joint rates only)"), std::string::npos) << err;
  EXPECT_NE(err.find("this plant takes joint rate commands only"), std::string::npos) << err;
  g.emulator().stop();
  const Log log = g.emulator_log();
  for (std::size_t row = 0; row < log.rows.size(); ++row)
    ASSERT_EQ(log.at(row, "enable_bits") == 7 && log.vec(row, "dq_ref").norm() > 0, false)
        << "no controller command reached the robot, row " << row;
}

// The robot starts away from the plan's start posture: the bridge tares the gauge (finding the
// emulator's true offset of 1234 counts), homes the arm to q0 slowly, and only then runs.
TEST(HwPath, BridgeTaresAndHomesBeforeTheRun) {
  HwGraph g(kDomainHoming, "pivs_velocity", "lockstep", {}, {"--initial-q-deg", "134.6,-106.2,99.0"});
  const auto status = g.bridge().wait_for(std::chrono::seconds(90));
  ASSERT_TRUE(status);
  EXPECT_EQ(*status, 0) << g.bridge_err();
  const std::string err = g.bridge_err();
  std::smatch offset;
  ASSERT_TRUE(std::regex_search(err, offset, std::regex("strain gauge tared: offset ([0-9.]+) counts"))) << err;
  EXPECT_NEAR(std::stod(offset[1]), 1234.0, 1.0) << "the emulator's true offset";
  std::smatch homed;
  ASSERT_TRUE(std::regex_search(err, homed, std::regex("bridge ready: homed at \\[([-0-9.]+) ([-0-9.]+) ([-0-9.]+)\\] deg")))
      << err;
  const double q0_deg[3] = {139.6, -111.2, 103.0};
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(std::stod(homed[j + 1]), q0_deg[j], 0.06) << "joint " << j + 1;
  g.emulator().stop();
  const Log log = g.emulator_log();
  const trep::model::Vec3 q0(139.6, -111.2, 103.0);
  double max_rate = 0;
  std::size_t run_start = 0;
  for (std::size_t row = 0; row < log.rows.size(); ++row) {
    const trep::model::Vec3 q = log.vec(row, "q") * 180 / M_PI;
    if ((q - q0).cwiseAbs().maxCoeff() < 0.06 && log.vec(row, "dq_ref").isZero()) {
      run_start = row;
      break;
    }
    max_rate = std::max(max_rate, log.vec(row, "dq_ref").cwiseAbs().maxCoeff());
  }
  ASSERT_GT(run_start, 0u) << "the arm never reached q0 at rest";
  EXPECT_GT(max_rate, 0.1) << "it did move";
  EXPECT_LE(max_rate, 0.2 + 1e-9) << "no faster than homing.max_rate_rad_s";
}

// Ctrl-C while the bridge waits for the graph, with the robot found: a clean exit at once, and the
// robot left stopped (before, a status thread left running aborted the bridge).
TEST(HwPath, CtrlCWhileTheBridgeWaitsForTheGraph) {
  DomainShmGuard shm{kDomainCtrlC};
  const ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(kDomainCtrlC)}};
  const int rp = robot_port(kDomainCtrlC);
  TempDir dir;
  ChildProcess emulator("emulator", {binary("hw_bridge/trep_robot_emulator"), "--bridge", endpoint(rp + 1), "--port",
                                     std::to_string(rp)}, env, dir.file("emulator.out"), dir.file("emulator.err"));
  ChildProcess bridge("bridge", {binary("hw_bridge/trep_hw_bridge"), "--domain", std::to_string(kDomainCtrlC), "--robot",
                                 endpoint(rp), "--bind", endpoint(rp + 1)},
                      env, dir.file("bridge.out"), dir.file("bridge.err"));
  for (int i = 0; i < 400 && read_file(dir.file("bridge.err")).find("waiting for 1 state reader") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  const auto t0 = std::chrono::steady_clock::now();
  bridge.send_signal(SIGINT);
  const auto status = bridge.wait_for(std::chrono::seconds(5));
  ASSERT_TRUE(status);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000));
  EXPECT_EQ(*status, 0) << read_file(dir.file("bridge.err"));
  EXPECT_NE(read_file(dir.file("bridge.err")).find("interrupted while waiting for the graph"), std::string::npos)
      << read_file(dir.file("bridge.err"));
  emulator.stop();
}

TEST(HwPath, BridgeBadInputIsOneLineAndExit2) {
  TempDir dir;
  write_file(dir.file("bad.yaml"), "gauge: {counts_per_m: .nan}\n");
  const std::string bridge = binary("hw_bridge/trep_hw_bridge");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--device", dir.file("bad.yaml")}, "bad.yaml: "},
      {{"--robot", "nowhere"}, "expected HOST:PORT"},
      {{"--clock", "sometimes"}, "unknown clock mode 'sometimes'"},
      {{"--clock", "lockstep", "--robot", endpoint(robot_port(89)), "--connect-timeout", "0.3", "--domain", "89"},
       "no sensor packet from the robot"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {bridge};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const ProgramResult r = run_program(argv, {{"TREP_DOMAIN", "89"}}, std::chrono::seconds(30));
    EXPECT_EQ(r.status, 2) << c.message << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("trep_hw_bridge: error: "), std::string::npos) << r.err;
  }
  clean_shm_of_domain(89);
}
