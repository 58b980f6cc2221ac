// The real-time clock mode: the plant steps on the wall clock; a late command is counted and the
// previous one held. Runs alone (RUN_SERIAL) so that other tests' load does not make it late.
#include <gtest/gtest.h>

#include <signal.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "../support/machine_floor.hpp"
#include "../support/programs.hpp"
#include "trep/model/model.hpp"

using namespace trep::test_support;
using nlohmann::json;
using trep::ChildProcess;

namespace {
constexpr int kDomainRealtime = 73;
}  // namespace

TEST(ScenarioGraph, RealtimeClockRunsOnTheWallClock) {
  TempDir dir("test_realtime_floor");
  MachineFloor floor(dir);
  const auto t0 = std::chrono::steady_clock::now();
  const ScenarioRun run = run_scenario(kDomainRealtime, {"--clock", "realtime", "--law", "pivs"});
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::optional<long> floor_max_us = floor.stop_max_us();
  const std::regex late_re("late commands (\\d+)");
  std::smatch late, burst;
  const bool have_late = std::regex_search(run.result.err, late, late_re);
  const bool have_burst = std::regex_search(run.result.err, burst, std::regex("longest burst (\\d+)"));
  const bool held = run.result.status == 0 && have_late && have_burst && std::stoi(late[1]) < 400 &&
                    std::stoi(burst[1]) < 10 && run.result.err.find("safe stop") == std::string::npos;
  // A machine that itself stalled (cyclictest beside the run, at a higher priority than the
  // plant) cannot hold a 10-period watchdog: the safe stop is then the right outcome, and the test
  // says so instead of blaming the graph.
  if (const std::string stalled = floor.stalled(); !held && !stalled.empty())
    GTEST_SKIP() << stalled << ": " << (have_late ? late.str() : std::string("no summary")) << ", "
                 << (have_burst ? burst.str() : std::string("")) << "; exit " << run.result.status;
  ASSERT_EQ(run.result.status, 0) << run.result.err << "\ncyclictest max " << floor_max_us.value_or(-1) << " us";
  EXPECT_GE(wall_s, 4.0) << "4 s of plant time cannot take less wall time in real time";
  ASSERT_TRUE(have_late) << run.result.err;
  // Late commands are held, not fatal; on a loaded 2-core machine a few may happen.
  EXPECT_LT(std::stoi(late[1]), 400) << "more than 10 % of the periods missed their deadline";
  // A normal run never trips the watchdog (the launcher would fail on the plant's exit 3), and its
  // longest run of late periods stays below the default watchdog's 10.
  EXPECT_EQ(run.result.err.find("safe stop"), std::string::npos) << run.result.err;
  ASSERT_TRUE(have_burst) << run.result.err;
  EXPECT_LT(std::stoi(burst[1]), 10);
  const json pivs = json::parse(run.metrics_text).at("pivs");
  EXPECT_LT(pivs.at("hold_rms_base_x_m").get<double>(), 2e-4);
  EXPECT_TRUE(processes_on_domain(kDomainRealtime).empty());
}

namespace {
constexpr int kDomainWatchdog = 81;
constexpr int kWatchdogPeriods = 10;
}  // namespace

// Kill -9 the controller mid-run: the sim plant holds the last torque for at most the watchdog's
// periods, then applies the safe stop (zero torque plus joint damping) to the end, latched, and says so.
namespace {
// One real-time run whose controller is killed about 1 s into the motion; the plant's stderr and
// the log stay in `dir`.
void run_and_kill_controller(const TempDir& dir, const std::string& log_file) {
  const ChildProcess::Env env = {{"TREP_DOMAIN", std::to_string(kDomainWatchdog)}};
  auto program = [&](const std::string& exe, std::vector<std::string> args) {
    std::vector<std::string> argv = {binary(exe), "--domain", std::to_string(kDomainWatchdog)};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  };
  ChildProcess logger("logger", program("logger/trep_logger", {"--out", log_file}), env, dir.file("logger.out"),
                      dir.file("logger.err"));
  ChildProcess trajectory("trajectory", program("trajectory/trep_trajectory", {}), env, "", dir.file("trajectory.err"));
  // Scheduled as the launcher schedules a real-time run's controller: one below the plant.
  ChildProcess controller("controller",
                          program("controller/trep_controller", {"--law", "pivs", "--command-readers", "2",
                                                                 "--diagnostics-readers", "1", "--estimate-readers", "1",
                                                                 "--rt-priority", "79"}),
                          env, "", dir.file("controller.err"));
  ChildProcess plant("plant", program("plant_sim/trep_plant_sim",
                                      {"--clock", "realtime", "--expect-readers", "3", "--watchdog-periods",
                                       std::to_string(kWatchdogPeriods)}),
                     env, "", dir.file("plant.err"));
  for (int i = 0; i < 400 && read_file(dir.file("plant.err")).find("graph matched") == std::string::npos; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  EXPECT_NE(read_file(dir.file("plant.err")).find("graph matched"), std::string::npos) << read_file(dir.file("plant.err"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  controller.send_signal(SIGKILL);
  EXPECT_TRUE(controller.wait_for(std::chrono::seconds(5)));
  const auto plant_status = plant.wait_for(std::chrono::seconds(20));
  EXPECT_TRUE(plant_status) << "the plant must finish its run on its own";
  const std::string plant_err = read_file(dir.file("plant.err"));
  EXPECT_EQ(plant_status.value_or(-1), 3) << "a run that ended in a safe stop exits 3\n" << plant_err;
  EXPECT_NE(plant_err.find("safe stop (watchdog)"), std::string::npos) << plant_err;
  trajectory.stop();
  EXPECT_EQ(logger.stop(), 0) << read_file(dir.file("logger.err"));
}
}  // namespace

// Kill -9 the controller mid-run: the sim plant holds the last torque for at most the watchdog's
// periods, then applies the safe stop (zero torque plus joint damping) to the end, latched, and says so.
TEST(ScenarioGraph, RealtimeWatchdogStopsTheArmWhenTheControllerDies) {
  DomainShmGuard shm{kDomainWatchdog};
  // A stall before the kill can trip the watchdog first (doing its job, but not the one under
  // test): such an attempt is inconclusive and runs again, at most three times.
  constexpr int kAttempts = 3;
  std::unique_ptr<TempDir> dir;
  std::string log_file;
  std::uint64_t last_answered = 0;
  std::size_t first_safe = 0;
  Csv state_csv;
  for (int attempt = 1; attempt <= kAttempts; ++attempt) {
    dir = std::make_unique<TempDir>();
    log_file = dir->file("run.mcap");
    run_and_kill_controller(*dir, log_file);
    if (HasFailure()) return;
    const ProgramResult commands = run_program({binary("tools/trep_log/trep-log"), "export", log_file, "--topic",
                                                "trep/controller/command"});
    ASSERT_EQ(commands.status, 0) << commands.err;
    const Csv command_csv = parse_csv(commands.out);
    ASSERT_GT(command_csv.rows.size(), 500u) << "the controller ran for about a second";
    last_answered = static_cast<std::uint64_t>(command_csv.number(command_csv.rows.size() - 1, "seq"));

    const ProgramResult states = run_program({binary("tools/trep_log/trep-log"), "export", log_file, "--topic", "trep/plant/state"});
    ASSERT_EQ(states.status, 0) << states.err;
    state_csv = parse_csv(states.out);
    ASSERT_EQ(state_csv.rows.size(), 4000u) << "the plant keeps stepping (and publishing) to the plan's end";
    first_safe = 0;
    while (first_safe < state_csv.rows.size() && state_csv.number(first_safe, "safe_stop") == 0) ++first_safe;
    ASSERT_LT(first_safe, state_csv.rows.size()) << "no state reports the safe stop";
    if (static_cast<std::uint64_t>(state_csv.number(first_safe, "seq")) - 1 > last_answered) break;
    std::cerr << "attempt " << attempt << " inconclusive: the safe stop came before the kill\n"
              << read_file(dir->file("plant.err"));
    ASSERT_LT(attempt, kAttempts) << "every attempt stopped before the controller was killed";
  }
  // State s reports the command held over period s - 1.
  const std::uint64_t first_safe_period = static_cast<std::uint64_t>(state_csv.number(first_safe, "seq")) - 1;
  EXPECT_GT(first_safe_period, last_answered) << "no safe stop while the controller answered";
  EXPECT_LE(first_safe_period, last_answered + kWatchdogPeriods + 1) << "the safe stop came too late";

  const trep::model::TrepModel model = trep::model::load_model(source("model/trep_r.yaml"));
  double dq_at_stop = 0, dq_at_end = 0;
  for (std::size_t row = first_safe; row < state_csv.rows.size(); ++row) {
    ASSERT_EQ(state_csv.number(row, "safe_stop"), 1) << "the safe stop latches, row " << row;
    trep::model::Vec3 dq_before, tau;
    for (int j = 0; j < 3; ++j) {
      dq_before[j] = state_csv.number(row - 1, "dq[" + std::to_string(j) + "]");
      tau[j] = state_csv.number(row, "tau_applied[" + std::to_string(j) + "]");
    }
    EXPECT_LT((tau - trep::model::safe_stop_torque(model.params, dq_before)).cwiseAbs().maxCoeff(), 1e-12)
        << "zero torque plus joint damping, row " << row;
    if (row == first_safe) dq_at_stop = dq_before.norm();
    dq_at_end = dq_before.norm();
  }
  EXPECT_LT(dq_at_end, 0.5 * dq_at_stop) << "the damping slows the arm";
  EXPECT_TRUE(processes_on_domain(kDomainWatchdog).empty());
}
