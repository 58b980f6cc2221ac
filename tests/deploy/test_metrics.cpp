#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "trep/experiment/metrics.hpp"

using trep::experiment::RunSample;

TEST(Metrics, WindowsAndExtremes) {
  std::vector<RunSample> samples;
  for (int k = 0; k < 4000; ++k) {
    RunSample s;
    s.t_s = k * 1e-3;
    s.base_x_m = s.t_s < 3.0 ? 0.002 * std::sin(20 * s.t_s) : 1e-4 * ((k % 2) ? 1 : -1);
    s.tip_error_m = s.t_s < 3.0 ? 1e-3 : 1e-6;
    s.det_jjt = 1e-3 + (s.t_s - 1.25) * (s.t_s - 1.25);
    s.tau_nm = {1.0 * (k == 10), -2.0 * (k == 20), 0.5};
    samples.push_back(s);
  }
  const auto m = trep::experiment::compute_metrics(samples, 3.0);
  EXPECT_NEAR(m.max_abs_base_x_m, 0.002, 1e-8);
  EXPECT_NEAR(m.hold_rms_base_x_m, 1e-4, 1e-15);
  EXPECT_DOUBLE_EQ(m.hold_max_abs_base_x_m, 1e-4);
  EXPECT_DOUBLE_EQ(m.max_tip_error_m, 1e-3);
  EXPECT_DOUBLE_EQ(m.final_tip_error_m, 1e-6);
  EXPECT_DOUBLE_EQ(m.t_min_det_jjt_s, 1.25);
  EXPECT_EQ(m.max_abs_tau_nm, (std::array<double, 3>{1.0, 2.0, 0.5}));
  const auto json = nlohmann::json::parse(trep::experiment::metrics_json({{"pivs", m}}));
  EXPECT_EQ(json["pivs"]["t_min_det_jjt_s"].get<double>(), m.t_min_det_jjt_s);
  EXPECT_EQ(json["pivs"]["hold_rms_base_x_m"].get<double>(), m.hold_rms_base_x_m);  // exact round trip
}

TEST(Metrics, EmptyOrNoHoldIsAnError) {
  EXPECT_THROW(trep::experiment::compute_metrics({}, 3.0), std::invalid_argument);
  EXPECT_THROW(trep::experiment::compute_metrics({RunSample{}}, 3.0), std::invalid_argument);
}
