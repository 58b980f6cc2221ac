#include "trep/experiment/metrics.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace trep::experiment {

RunMetrics compute_metrics(const std::vector<RunSample>& samples, double motion_end_s) {
  if (samples.empty()) throw std::invalid_argument("no samples to compute metrics from");
  RunMetrics m;
  m.samples = samples.size();
  m.min_det_jjt = std::numeric_limits<double>::infinity();
  double hold_sum_sq = 0;
  std::size_t hold_count = 0;
  for (const RunSample& s : samples) {
    const double abs_x = std::abs(s.base_x_m);
    if (s.t_s < motion_end_s) {
      m.max_abs_base_x_m = std::max(m.max_abs_base_x_m, abs_x);
      m.max_tip_error_m = std::max(m.max_tip_error_m, s.tip_error_m);
    } else {
      hold_sum_sq += s.base_x_m * s.base_x_m;
      ++hold_count;
      m.hold_max_abs_base_x_m = std::max(m.hold_max_abs_base_x_m, abs_x);
    }
    if (s.safe_stop && !m.safe_stop_t_s) m.safe_stop_t_s = s.t_s;
    if (s.det_jjt < m.min_det_jjt) {
      m.min_det_jjt = s.det_jjt;
      m.t_min_det_jjt_s = s.t_s;
    }
    for (int j = 0; j < 3; ++j) {
      m.max_abs_tau_nm[j] = std::max(m.max_abs_tau_nm[j], std::abs(s.tau_nm[j]));
      m.max_abs_qdd_rad_s2[j] = std::max(m.max_abs_qdd_rad_s2[j], std::abs(s.qdd_rad_s2[j]));
    }
  }
  if (hold_count == 0) throw std::invalid_argument("no samples in the hold window");
  m.hold_rms_base_x_m = std::sqrt(hold_sum_sq / static_cast<double>(hold_count));
  m.final_tip_error_m = samples.back().tip_error_m;
  return m;
}

std::string metrics_json(const std::vector<std::pair<std::string, RunMetrics>>& runs) {
  nlohmann::ordered_json root = nlohmann::ordered_json::object();
  for (const auto& [law, m] : runs) {
    root[law] = {{"max_abs_base_x_m", m.max_abs_base_x_m},
                 {"hold_rms_base_x_m", m.hold_rms_base_x_m},
                 {"hold_max_abs_base_x_m", m.hold_max_abs_base_x_m},
                 {"max_tip_error_m", m.max_tip_error_m},
                 {"final_tip_error_m", m.final_tip_error_m},
                 {"min_det_jjt", m.min_det_jjt},
                 {"t_min_det_jjt_s", m.t_min_det_jjt_s},
                 {"max_abs_tau_nm", m.max_abs_tau_nm},
                 {"max_abs_qdd_rad_s2", m.max_abs_qdd_rad_s2},
                 {"samples", m.samples}};
    if (m.safe_stop_t_s) root[law]["safe_stop_t_s"] = *m.safe_stop_t_s;  // only for a run the plant stopped
    if (m.late_periods) root[law]["late_periods"] = *m.late_periods;     // only for a real-time run
  }
  return root.dump(2) + "\n";
}

}  // namespace trep::experiment
