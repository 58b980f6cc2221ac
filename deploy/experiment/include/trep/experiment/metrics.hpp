#pragma once
// The per-law summary of a scenario run (shared/docs/interfaces.md, metrics.json), computed from
// the recorded samples. Pure: the same samples always give bit-identical numbers.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace trep::experiment {

struct RunSample {
  double t_s = 0;
  double base_x_m = 0;
  double tip_error_m = 0;   // |x_d - x|
  double det_jjt = 0;
  std::array<double, 3> tau_nm{};
  std::array<double, 3> qdd_rad_s2{};
  bool safe_stop = false;   // the plant held its safe stop over the previous period
};

struct RunMetrics {
  double max_abs_base_x_m = 0;        // during the motion [0, motion_end)
  double hold_rms_base_x_m = 0;       // hold [motion_end, end]
  double hold_max_abs_base_x_m = 0;
  double max_tip_error_m = 0;         // during the motion
  double final_tip_error_m = 0;
  double min_det_jjt = 0;
  double t_min_det_jjt_s = 0;
  std::array<double, 3> max_abs_tau_nm{};
  std::array<double, 3> max_abs_qdd_rad_s2{};
  std::size_t samples = 0;
  std::optional<double> safe_stop_t_s;  // the first sample in the plant's safe stop, if any
  std::optional<std::uint64_t> late_periods;  // real time: periods that held the previous command (from the plant's states)
};

// Throws std::invalid_argument if there are no samples or none in the hold window.
RunMetrics compute_metrics(const std::vector<RunSample>& samples, double motion_end_s);

// {"law": {...}, ...} with every double printed to round-trip exactly.
std::string metrics_json(const std::vector<std::pair<std::string, RunMetrics>>& runs);

}  // namespace trep::experiment
