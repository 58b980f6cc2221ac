// A composed deployment on real DDS (domains 210-217): trajectory, controller, the Simbody plant
// and the logger as components of one container process (trep_composed), against the same graph
// as processes.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <future>
#include <regex>
#include <thread>

#include "../support/programs.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainProcesses = 210;
constexpr int kDomainComposed = 211;
constexpr int kDomainInterrupt = 212;
constexpr int kDomainComponentError = 213;
constexpr int kDomainLauncherInterrupt = 214;
constexpr int kDomainLauncherError = 215;
constexpr int kDomainSweep = 216;  // and 217: a job's domain each

ScenarioRun launch(const std::string& config, int domain, const std::vector<std::string>& flags) {
  const DomainShmGuard shm_guard{domain};
  return run_scenario(domain, flags, config);
}

// The flags every component of a container run by hand gets, as the launcher gives its processes.
std::vector<std::string> common_flags(int domain) {
  return {"--model", source("model/trep_r.yaml"), "--qos", source("deploy/qos.xml"), "--domain", std::to_string(domain),
          "--graph", "composed-test"};
}

std::vector<std::string> container_argv(int domain, const std::string& log_file, const std::vector<std::string>& trajectory_flags,
                                        const std::string& clock) {
  const std::vector<std::string> common = common_flags(domain);
  std::vector<std::string> argv = {binary("deploy/composed/trep_composed")};
  auto component = [&](const std::string& name, const std::vector<std::string>& own) {
    argv.push_back(name);
    argv.insert(argv.end(), common.begin(), common.end());
    argv.insert(argv.end(), own.begin(), own.end());
  };
  component("logger", {"--out", log_file});
  component("trajectory", trajectory_flags);
  component("controller", {"--law", "pivs", "--peers", "trep_logger,trep_trajectory,trep_plant_sim"});
  component("plant_sim", {"--clock", clock, "--rt-priority", "0", "--peers",
                          "trep_logger,trep_trajectory,trep_controller", "--expect-readers", "3"});
  return argv;
}

// A closed MCAP file ends with the magic it starts with (a crashed recording does not).
bool closed_mcap(const std::string& path) {
  const std::string text = read_file(path);
  const std::string magic = "\x89MCAP0\r\n";
  return text.size() > 2 * magic.size() && text.compare(0, magic.size(), magic) == 0 &&
         text.compare(text.size() - magic.size(), magic.size(), magic) == 0;
}

}  // namespace

// The point of lockstep: the same numbers whatever the deployment, for every law.
TEST(Composed, LockstepMetricsAreBitIdenticalToTheProcessGraphForEveryLaw) {
  TempDir dir("test_composed");
  const std::string config = write_deploy_config(dir, kEveryLawRuns);
  auto processes = std::async(std::launch::async, [&] { return launch(config, kDomainProcesses, {}); });
  const ScenarioRun composed = launch(config, kDomainComposed, {"--deployment", "composed"});
  const ScenarioRun separate = processes.get();
  ASSERT_EQ(separate.result.status, 0) << separate.result.err;
  ASSERT_EQ(composed.result.status, 0) << composed.result.err;
  // It did run composed: the launcher says so for each run.
  EXPECT_NE(composed.result.err.find("composed deployment"), std::string::npos) << composed.result.err;
  EXPECT_EQ(separate.result.err.find("composed deployment"), std::string::npos) << separate.result.err;
  // Fast DDS delivered intra-process, in the writer's thread: the trajectory's state listener (which
  // publishes the plan) ran on the plant's loop thread, whose log lines carry the plant's name.
  EXPECT_TRUE(std::regex_search(composed.result.err, std::regex(R"(\[trep_plant_sim\] info: published plan)")))
      << composed.result.err;
  ASSERT_FALSE(separate.metrics_text.empty());
  for (const char* law : {"pivs", "pinv", "pivs_velocity", "pinv_velocity", "scvs", "pivs_sr"})
    EXPECT_NE(composed.metrics_text.find(std::string("\"") + law + "\""), std::string::npos) << law;
  EXPECT_EQ(composed.metrics_text, separate.metrics_text) << "a composed lockstep run must reproduce the process graph bit for bit";
  EXPECT_TRUE(processes_on_domain(kDomainProcesses).empty()) << "processes left running";
  EXPECT_TRUE(processes_on_domain(kDomainComposed).empty()) << "processes left running";
}

// One Ctrl-C stops every component in order, the logger last with its log closed.
TEST(Composed, CtrlCStopsTheContainerWithinABoundWithAClosedLog) {
  const DomainShmGuard shm_guard{kDomainInterrupt};
  TempDir dir("test_composed_interrupt");
  const std::string log_file = dir.file("run.mcap");
  trep::ChildProcess container("trep_composed", container_argv(kDomainInterrupt, log_file, {}, "realtime"),
                         {{"TREP_DOMAIN", std::to_string(kDomainInterrupt)}}, dir.file("out"), dir.file("err"));
  // Running in real time (a 4 s plan): wait until the log has data, then interrupt mid-run.
  const auto started = std::chrono::steady_clock::now();
  while (!std::filesystem::exists(log_file + ".active") && std::chrono::steady_clock::now() - started < 20s)
    std::this_thread::sleep_for(50ms);
  std::this_thread::sleep_for(1500ms);
  ASSERT_TRUE(container.running()) << read_file(dir.file("err"));
  container.send_signal(SIGINT);
  const auto t0 = std::chrono::steady_clock::now();
  const std::optional<int> status = container.wait_for(std::chrono::milliseconds(8000));
  const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(status.has_value()) << "the container did not stop within 8 s of SIGINT";
  EXPECT_EQ(*status, 0) << read_file(dir.file("err"));
  EXPECT_LT(stop_s, 5.0);
  EXPECT_TRUE(closed_mcap(log_file)) << "the logger closes its log on Ctrl-C";
  EXPECT_FALSE(std::filesystem::exists(log_file + ".active"));
  const std::string out = read_file(dir.file("out"));
  EXPECT_NE(out.find("trep/plant/state"), std::string::npos) << "the logger's summary: " << out;
  const std::string err = read_file(dir.file("err"));
  EXPECT_NE(err.find("[trep_plant_sim]"), std::string::npos) << "log lines name their component: " << err;
  EXPECT_NE(err.find("interrupted"), std::string::npos) << err;
  EXPECT_TRUE(processes_on_domain(kDomainInterrupt).empty());
}

// A component's start-up error stops the whole container, named, with a non-zero exit and no hang.
TEST(Composed, AComponentErrorStopsTheContainerNamingTheComponent) {
  const DomainShmGuard shm_guard{kDomainComponentError};
  TempDir dir("test_composed_error");
  write_file(dir.file("plan.yaml"), "name: broken\nsegments: 3\n");
  const auto t0 = std::chrono::steady_clock::now();
  const ProgramResult r = run_program(container_argv(kDomainComponentError, dir.file("run.mcap"), {"--plan", dir.file("plan.yaml")}, "lockstep"),
                                      {{"TREP_DOMAIN", std::to_string(kDomainComponentError)}}, std::chrono::seconds(60));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 30s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("trep_composed: trajectory: error: " + dir.file("plan.yaml")), std::string::npos) << r.err;
  EXPECT_TRUE(processes_on_domain(kDomainComponentError).empty());
}

// Through the launcher: a component that fails at start-up (a malformed friction model for
// pivs_sr, which only the controller reads) is named by the container and by the launcher.
TEST(Composed, TheLauncherNamesTheComponentThatFailed) {
  const DomainShmGuard shm_guard{kDomainLauncherError};
  TempDir dir("test_composed_launcher_error");
  write_file(dir.file("friction.yaml"), "viscous_n_m_s_rad: [1, 2]\n");
  const std::string config =
      write_deploy_config(dir, "deployment: composed\nruns:\n  - {law: pivs_sr, friction: " + dir.file("friction.yaml") + "}\n");
  const ScenarioRun r = launch(config, kDomainLauncherError, {});
  EXPECT_EQ(r.result.status, 2) << r.result.err;
  EXPECT_NE(r.result.err.find("trep_composed: controller: error: " + dir.file("friction.yaml")), std::string::npos) << r.result.err;
  EXPECT_NE(r.result.err.find("process 'composed' ended unexpectedly"), std::string::npos) << r.result.err;
  // It failed before its lifecycle writer existed: among the components without a final status.
  EXPECT_TRUE(std::regex_search(r.result.err, std::regex("no final status from component [^(]*trep_controller"))) << r.result.err;
  EXPECT_TRUE(processes_on_domain(kDomainLauncherError).empty());
}

// The launcher's Ctrl-C stops the container (the logger inside it last) and exits 130.
TEST(Composed, LauncherCtrlCStopsTheComposedGraph) {
  const DomainShmGuard shm_guard{kDomainLauncherInterrupt};
  BackgroundLaunch run(kDomainLauncherInterrupt, {"--clock", "realtime", "--law", "pivs", "--deployment", "composed"});
  ASSERT_NE(wait_for_process(kDomainLauncherInterrupt, "trep_composed"), 0) << run.err();
  std::this_thread::sleep_for(1500ms);
  run.launcher.send_signal(SIGINT);
  const std::optional<int> status = run.launcher.wait_for(std::chrono::milliseconds(10000));
  ASSERT_TRUE(status.has_value()) << "the launcher did not stop within 10 s";
  EXPECT_EQ(*status, 130) << run.err();
  EXPECT_TRUE(processes_on_domain(kDomainLauncherInterrupt).empty()) << "processes left running";
}

// A parameter study: each variant of a sweep runs composed, in a container of its own.
TEST(Composed, ASweepRunsItsVariantsComposed) {
  const DomainShmGuard shm_first{kDomainSweep}, shm_second{kDomainSweep + 1};
  TempDir dir("test_composed_sweep");
  const std::string config =
      write_deploy_config(dir, "deployment: composed\ndomain_id: " + std::to_string(kDomainSweep) + "\nsweep: {law: [pivs, pinv]}\n");
  TempDir out("test_composed_sweep_out");
  const ProgramResult r = run_program({binary("deploy/trep_launch"), "--config", config, "--bin-dir", TREP_BINARY_DIR, "--out",
                                       out.path(), "--jobs", "2"},
                                      {}, std::chrono::seconds(300));
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* variant : {"v0", "v1"}) {
    // The variant's launcher started one container (its output file), no process per component.
    EXPECT_TRUE(std::filesystem::exists(out.file(std::string(variant) + "/composed.log"))) << variant;
    EXPECT_FALSE(std::filesystem::exists(out.file(std::string(variant) + "/controller.log"))) << variant;
  }
  const std::string metrics = read_file(out.file("metrics.json"));
  EXPECT_NE(metrics.find("\"v1\""), std::string::npos) << metrics;
  EXPECT_TRUE(processes_on_domain(kDomainSweep).empty());
  EXPECT_TRUE(processes_on_domain(kDomainSweep + 1).empty());
}

TEST(Composed, HelpAndBadFlags) {
  const ProgramResult help = run_program({binary("deploy/composed/trep_composed"), "--help"});
  EXPECT_EQ(help.status, 0);
  for (const char* sub : {"logger", "trajectory", "controller", "plant_sim"}) EXPECT_NE(help.out.find(sub), std::string::npos) << sub;
  const ProgramResult plant_help = run_program({binary("deploy/composed/trep_composed"), "plant_sim", "--help"});
  EXPECT_EQ(plant_help.status, 0);
  EXPECT_NE(plant_help.out.find("--clock"), std::string::npos) << plant_help.out;
  const ProgramResult bad = run_program({binary("deploy/composed/trep_composed"), "trajectory", "controller", "--law-typo", "pivs", "plant_sim"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--law-typo"), std::string::npos) << bad.err;
  const ProgramResult missing = run_program({binary("deploy/composed/trep_composed"), "trajectory", "plant_sim"});
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.err.find("controller"), std::string::npos) << missing.err;
  const ProgramResult bad_deployment = run_program({binary("deploy/trep_launch"), "--deployment", "threads", "--law", "pivs"});
  EXPECT_EQ(bad_deployment.status, 2);
  EXPECT_NE(bad_deployment.err.find("--deployment"), std::string::npos) << bad_deployment.err;
}
