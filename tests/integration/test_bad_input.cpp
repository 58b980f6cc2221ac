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

const std::vector<std::string> kPrograms = {"controller/trep_controller", "trajectory/trep_trajectory",
                                            "plant_sim/trep_plant_sim", "deploy/trep_launch",
                                            "logger/trep_logger", "logger/trep-log"};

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
  write_file(dir.file("missing.yaml"), model_with("  damping_n_s_m: 5.2\n", ""));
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
                        "start_timeout_s: must be > 0");
}

TEST(BadInput, BadTrajectoryPlanAndDomain) {
  TempDir dir;
  write_file(dir.file("plan.yaml"), "segments:\n  - line: {to: [0.1, .inf], duration_s: 1}\n");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory"), "--plan", dir.file("plan.yaml")}),
                        "segments[0].line.to[1]: expected a finite number");
  expect_one_line_error(run_program({binary("trajectory/trep_trajectory")}, {{"TREP_DOMAIN", "abc"}}),
                        "TREP_DOMAIN: expected a domain id in 0..232, got 'abc'");
}

// Ctrl-C while a program waits for its peers ends it at once and cleanly (exit 0), with nothing
// left behind; before, the controller waited out its 30 s start timeout.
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
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000)) << argv[0];
    EXPECT_EQ(*status, 0) << argv[0] << ": " << read_file(dir.file("err"));
  }
  EXPECT_TRUE(processes_on_domain(kDomain).empty());
}
