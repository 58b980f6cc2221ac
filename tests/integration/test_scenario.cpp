// Multi-process tests: the real launcher starts the real trajectory, controller and Simbody
// plant processes on a private DDS domain and runs the paper's scenario in lockstep.
#include <gtest/gtest.h>

#include <signal.h>

#include <nlohmann/json.hpp>
#include <cstdlib>
#include <future>
#include <regex>
#include <thread>

#include "../support/programs.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {

// One domain per test so parallel tests never cross-talk. TREP_SCENARIO_DOMAIN moves this one
// (scripts/sanitize.sh: 110, so that a sanitized run and a normal ctest on one machine never meet).
const int kDomainDeterminism = [] {
  const char* text = std::getenv("TREP_SCENARIO_DOMAIN");
  return text != nullptr && *text != '\0' ? std::atoi(text) : 71;
}();

}  // namespace

// Two launches at once on one domain: each graph (its own graph id, so its own DDS partition) sees
// only itself, and both reproduce the paper bit for bit.
TEST(ScenarioGraph, ReproducesThePaperBitIdenticallyInTwoGraphsOnOneDomain) {
  auto concurrent = std::async(std::launch::async, [] { return run_scenario(kDomainDeterminism); });
  const ScenarioRun first = run_scenario(kDomainDeterminism);
  const ScenarioRun second = concurrent.get();
  ASSERT_EQ(first.result.status, 0) << first.result.err;
  ASSERT_EQ(second.result.status, 0) << second.result.err;
  EXPECT_TRUE(processes_on_domain(kDomainDeterminism).empty()) << "processes left running";
  EXPECT_EQ(first.metrics_text, second.metrics_text) << "lockstep runs must be deterministic";
  EXPECT_TRUE(trep::shm_port_files(kDomainDeterminism).empty()) << "a clean run leaves no shared-memory ports";

  const json metrics = json::parse(first.metrics_text);
  const json& pivs = metrics.at("pivs");
  const json& pinv = metrics.at("pinv");
  // PIVS suppresses the hold-phase vibration: at most 1/3 of plain pseudoinverse control's.
  EXPECT_LE(pivs.at("hold_rms_base_x_m").get<double>(), pinv.at("hold_rms_base_x_m").get<double>() / 3.0);
  for (const json* law : {&pivs, &pinv}) {
    // model.md: the near-singular pass at 1.2-1.3 s, det(J J^T) of order 1e-4 m^4, never zero.
    EXPECT_GE(law->at("t_min_det_jjt_s").get<double>(), 1.2);
    EXPECT_LE(law->at("t_min_det_jjt_s").get<double>(), 1.3);
    EXPECT_GT(law->at("min_det_jjt").get<double>(), 3e-5);
    EXPECT_LT(law->at("min_det_jjt").get<double>(), 5e-4);
    // Tip error below about 1 mm in the circle (uncompensated friction).
    EXPECT_LT(law->at("max_tip_error_m").get<double>(), 1.5e-3);
    EXPECT_GT(law->at("max_tip_error_m").get<double>(), 1e-4);
    for (int j = 0; j < 3; ++j) EXPECT_LT(law->at("max_abs_tau_nm")[j].get<double>(), 3.0);
  }
  // Every law of the config ran through the graph.
  for (const char* law : {"pivs_velocity", "scvs", "pivs_sr"}) EXPECT_TRUE(metrics.contains(law)) << law;
  // pivs_sr (identified friction) is no worse than pivs on the reference scenario.
  const json& sr = metrics.at("pivs_sr");
  EXPECT_LE(sr.at("hold_rms_base_x_m").get<double>(), pivs.at("hold_rms_base_x_m").get<double>());
  EXPECT_LE(sr.at("max_tip_error_m").get<double>(), pivs.at("max_tip_error_m").get<double>());
  EXPECT_LE(sr.at("max_abs_base_x_m").get<double>(), pivs.at("max_abs_base_x_m").get<double>());
  // The velocity law through the plant's servo also suppresses the hold vibration.
  EXPECT_LE(metrics.at("pivs_velocity").at("hold_rms_base_x_m").get<double>(),
            pinv.at("hold_rms_base_x_m").get<double>() / 3.0);
  // Base displacement in the circle: about 2 mm with PIVS, about 4 mm without.
  EXPECT_GT(pivs.at("max_abs_base_x_m").get<double>(), 1e-3);
  EXPECT_LT(pivs.at("max_abs_base_x_m").get<double>(), 3e-3);
  EXPECT_GT(pinv.at("max_abs_base_x_m").get<double>(), 2e-3);
  EXPECT_LT(pinv.at("max_abs_base_x_m").get<double>(), 8e-3);
  // Hold: PIVS leaves a few hundredths of a mm and the micrometre-level tip error; b_b = 0 rings with mm.
  EXPECT_LT(pivs.at("hold_rms_base_x_m").get<double>(), 1e-4);
  EXPECT_GT(pinv.at("hold_max_abs_base_x_m").get<double>(), 5e-4);
  EXPECT_LT(pivs.at("final_tip_error_m").get<double>(), 2e-5);
  EXPECT_GT(pinv.at("final_tip_error_m").get<double>(), pivs.at("final_tip_error_m").get<double>());
}

namespace {
constexpr int kDomainInterrupt = 74;

}  // namespace

TEST(ScenarioGraph, CtrlCStopsEverythingCleanly) {
  const DomainShmGuard shm_guard{kDomainInterrupt};
  BackgroundLaunch run(kDomainInterrupt, {"--clock", "realtime", "--law", "pivs"});
  ASSERT_NE(wait_for_process(kDomainInterrupt, "trep_plant_sim"), 0) << run.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  run.launcher.send_signal(SIGINT);
  const auto status = run.launcher.wait_for(std::chrono::seconds(20));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(*status, 130) << run.err();
  EXPECT_TRUE(processes_on_domain(kDomainInterrupt).empty()) << "processes left running";
  EXPECT_TRUE(trep::shm_port_files(kDomainInterrupt).empty()) << "a clean stop releases its shared memory";
}
