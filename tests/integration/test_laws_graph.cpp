// Issue 4 in the real graph: every law in lockstep, and pivs_sr against pivs from the same run on
// model.md's near-singular variant, with the identified friction model exact and mis-scaled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "../support/programs.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {

constexpr int kDomainNearSingular = 78;

double peak(const json& per_joint) {
  double m = 0;
  for (const auto& v : per_joint) m = std::max(m, std::abs(v.get<double>()));
  return m;
}

// Runs the launcher on the circle of `radius_m` with `runs` (YAML list items) in lockstep, the
// friction identified from the run named pivs; returns metrics.json.
json run_laws(double radius_m, const std::string& runs, int domain) {
  TempDir dir("test_laws_graph");
  const std::string config = write_deploy_config(dir, "trajectory: {radius_m: " + std::to_string(radius_m) +
                                                          "}\nfriction_identification: {from_run: pivs}\nruns:\n" + runs);
  const ProgramResult run = run_program({binary("deploy/trep_launch"), "--config", config, "--bin-dir",
                                         TREP_BINARY_DIR, "--out", dir.path(), "--domain", std::to_string(domain)},
                                        {}, std::chrono::seconds(300));
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("friction identified from"), std::string::npos) << run.out;
  EXPECT_TRUE(processes_on_domain(domain).empty());
  const std::string text = read_file(dir.file("metrics.json"));
  return text.empty() ? json::object() : json::parse(text);
}

}  // namespace

TEST(LawsGraph, PivsSrMeetsTheGoalOnTheNearSingularVariant) {
  const json m = run_laws(0.0715, R"(  - {law: pivs}
  - {law: pivs_sr, friction: identified}
  - {law: pivs_sr, name: pivs_sr_x0.5, friction: identified, friction_scale: 0.5}
  - {law: pivs_sr, name: pivs_sr_x1.2, friction: identified, friction_scale: 1.2}
  - {law: pivs_sr, name: pivs_sr_x1.5, friction: identified, friction_scale: 1.5}
)", kDomainNearSingular);
  ASSERT_TRUE(m.contains("pivs_sr_x1.5"));
  const json& pivs = m.at("pivs");
  // model.md: plain PIVS gets violent here (peak |q''| ~87 rad/s^2, |tau| ~3.5 N m).
  EXPECT_GT(peak(pivs.at("max_abs_qdd_rad_s2")), 60.0);
  EXPECT_GT(peak(pivs.at("max_abs_tau_nm")), 2.5);
  constexpr double kRequiredReduction = 2.0;
  constexpr double kAllowedTipErrorGrowth = 2.0;
  for (const char* name : {"pivs_sr", "pivs_sr_x0.5", "pivs_sr_x1.2"}) {
    const json& sr = m.at(name);
    EXPECT_LE(peak(sr.at("max_abs_qdd_rad_s2")) * kRequiredReduction, peak(pivs.at("max_abs_qdd_rad_s2"))) << name;
    EXPECT_LE(peak(sr.at("max_abs_tau_nm")) * kRequiredReduction, peak(pivs.at("max_abs_tau_nm"))) << name;
    EXPECT_LE(sr.at("hold_rms_base_x_m").get<double>(), pivs.at("hold_rms_base_x_m").get<double>()) << name;
    EXPECT_LE(sr.at("max_tip_error_m").get<double>(), kAllowedTipErrorGrowth * pivs.at("max_tip_error_m").get<double>())
        << name;
  }
  // Over-compensation is the dangerous side: 1.5x must stay stable and finite, within the limits.
  const json& over = m.at("pivs_sr_x1.5");
  EXPECT_LT(over.at("max_tip_error_m").get<double>(), 5e-3);
  EXPECT_LT(over.at("hold_rms_base_x_m").get<double>(), 1e-3);
  EXPECT_LT(peak(over.at("max_abs_tau_nm")), 3.0);
}

TEST(LawsGraph, PivsSrCompletesTheCircleAtOneMillimetreMargin) {
  // model.md: at radius 0.073 m (about 1 mm reach margin) plain PIVS diverges; pivs_sr, with the
  // friction identified from a pivs run of the same circle, must complete it with limited commands.
  const json m = run_laws(0.073, "  - {law: pivs}\n  - {law: pivs_sr, friction: identified}\n", kDomainNearSingular + 1);
  ASSERT_TRUE(m.contains("pivs_sr"));
  const json& pivs = m.at("pivs");
  const json& sr = m.at("pivs_sr");
  // PIVS is violent here: the torque limits (5, 3, 3 N m) are reached.
  EXPECT_GE(peak(pivs.at("max_abs_tau_nm")), 2.9);
  // pivs_sr stays on the path with commands well inside the limits.
  EXPECT_LT(sr.at("max_tip_error_m").get<double>(), 1e-3);
  EXPECT_LT(sr.at("final_tip_error_m").get<double>(), 1e-4);
  EXPECT_LT(peak(sr.at("max_abs_tau_nm")), 2.0);
  EXPECT_LT(peak(sr.at("max_abs_qdd_rad_s2")), 150.0);
  EXPECT_LT(sr.at("hold_rms_base_x_m").get<double>(), pivs.at("hold_rms_base_x_m").get<double>());
}
