#pragma once
// A recorded run as the experiment reads it: decoded from its MCAP log, its metrics, the friction
// identified from it, and the Fig. 6 panels of several runs.
#include <trep.h>

#include <optional>
#include <string>
#include <vector>

#include "trep/experiment/metrics.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/model/model.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace trep::experiment {

// The metrics sample of one period, from the controller's diagnostics (one place for the launcher's
// live monitor and for the log).
RunSample run_sample(const ControllerDiagnostics& d);

struct RunLog {
  std::string path;
  std::string law;
  mcap::FileInfo info;
  std::vector<PlantState> states;                  // by seq
  std::vector<ControllerDiagnostics> diagnostics;  // by seq
  std::optional<trajectory::Plan> plan;
  std::optional<BaseEstimate> base_estimate;       // the last one published
  double motion_end_s = 0;                         // start of the plan's final hold
};

// Throws mcap::McapError / std::runtime_error with a one-line message naming the file.
RunLog load_run(const std::string& path);
// With `late_periods` from the plant's states when any period was late (a real-time run).
RunMetrics metrics_of(const RunLog& run);

// Joint viscous friction identified from a logged run: per period k, the arm rows of the EOM give
// tau_applied(k-1) - H_m q''(k) - H_bm^T x_b''(k) - c_m(q, q') = D_m q'(k), fitted by least squares
// per joint (the model's inertia is known; the plant's friction is not read from anywhere).
struct FrictionFit {
  model::Vec3 viscous_n_m_s_rad = model::Vec3::Zero();
  model::Vec3 r_squared = model::Vec3::Zero();  // share of the residual torque the fit explains
  std::size_t samples = 0;
};
// Throws std::runtime_error if the log holds too little joint motion to identify anything.
FrictionFit identify_friction(const RunLog& run, const model::ModelParams& params);
// The friction model file trep_controller --friction loads.
std::string friction_yaml(const FrictionFit& fit, const std::string& source);

// A 1, 2 or 5 times 10^k step that cuts `range` into at most `max_ticks` intervals (range > 0,
// max_ticks >= 1), for axis tick labels that never crowd each other.
double axis_tick_step(double range, int max_ticks);

// The six Fig. 6 panels as PNG files (gnuplot, pngcairo) in `out_dir`, the runs overlaid.
std::vector<std::string> plot_runs(const std::vector<RunLog>& runs, const model::ModelParams& params,
                                   const std::string& out_dir);

}  // namespace trep::experiment
