#include "trep/experiment/run_log.hpp"

#include "trep/logger/recorder.hpp"

#include <fmt/format.h>
#include <trepPubSubTypes.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "trep/components/process.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/components/topics.hpp"
#include "trep/controller/friction_model.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/payload.hpp"
#include "trep/inspect/sample_converter.hpp"
#include "trep/logger/recorded_types.hpp"
#include "trep/trajectory/plan_message.hpp"

namespace trep::experiment {

namespace {

// A topic the analysis reads, decoded as the log's own IDL defines its type, into this build's type:
// members are matched by name, and those the analysis reads (`needed`) must be in the log's type.
template <class PubSub, class Msg>
class RecordedTopic {
 public:
  explicit RecordedTopic(std::vector<std::string> needed) : needed_(std::move(needed)) {}

  // False if the message does not decode; throws std::runtime_error naming the topic, the type and
  // the member if the log's type lacks a needed one.
  bool decode(logger::RecordedTypes& types, const mcap::Channel& c, const mcap::Message& m, Msg& out) {
    std::unique_ptr<inspect::SampleConverter>& converter = converters_[c.id];
    if (!converter) {
      PubSub type;
      try {
        converter = std::make_unique<inspect::SampleConverter>(types.type_of(c), inspect::compiled_type(type.getName()),
                                                               needed_);
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(fmt::format("{}: {} (the analysis reads it)", c.topic, e.what()));
      }
    }
    if (converter->same_layout()) return inspect::decode_typed<PubSub>(m.data, out);
    try {
      return inspect::decode_typed<PubSub>(converter->convert(m.data.data(), m.data.size()), out);
    } catch (const std::runtime_error&) {
      return false;
    }
  }

 private:
  std::vector<std::string> needed_;
  std::map<std::uint16_t, std::unique_ptr<inspect::SampleConverter>> converters_;  // by channel
};

template <class Msg>
void sort_by_seq(std::vector<Msg>& v) {
  std::stable_sort(v.begin(), v.end(), [](const Msg& a, const Msg& b) { return a.seq() < b.seq(); });
}

template <class Msg>
void require_unique_seqs(const std::vector<Msg>& sorted, const std::string& path, const char* topic) {
  std::size_t repeated = 0;
  for (std::size_t k = 1; k < sorted.size(); ++k) repeated += sorted[k].seq() == sorted[k - 1].seq();
  if (repeated > 0)
    throw std::runtime_error(
        fmt::format("{}: {} samples of {} repeat a seq: the log mixes several graphs", path, repeated, topic));
}

}  // namespace

RunSample run_sample(const ControllerDiagnostics& d) {
  RunSample r;
  r.t_s = d.plan_time_s();  // the metrics' windows are on the plan, wherever the plant's clock started
  r.base_x_m = d.base_x_m();
  r.tip_error_m = std::hypot(d.tip_error()[0], d.tip_error()[1]);
  r.det_jjt = d.det_jjt();
  r.tau_nm = d.tau_applied();  // what the actuators delivered (the servo's torque in velocity mode)
  r.qdd_rad_s2 = d.ddq();  // the plant's, whatever the law's mode
  r.safe_stop = d.plant_safe_stop();
  return r;
}

RunLog load_run(const std::string& path) {
  RunLog run;
  run.path = path;
  std::size_t undecodable = 0, plans = 0;
  logger::RecordedTypes types;
  // The members metrics_of, identify_friction, the plots and the launcher's summary read.
  RecordedTopic<PlantStatePubSubType, PlantState> states(
      {"seq", "stamp_s", "q", "dq", "ddq", "base_x_m", "base_ddx_m_s2", "tau_applied", "late_commands"});
  RecordedTopic<ControllerDiagnosticsPubSubType, ControllerDiagnostics> diagnostics(
      {"seq", "plan_time_s", "law", "x", "tip_error", "base_x_m", "ddq", "tau_applied", "plant_safe_stop", "det_jjt"});
  RecordedTopic<BaseEstimatePubSubType, BaseEstimate> base_estimates(
      {"seq", "stiffness_n_m", "damping_n_s_m", "natural_frequency_hz", "damping_ratio", "valid"});
  RecordedTopic<TrajectoryPlanPubSubType, TrajectoryPlan> plan({"name", "t_origin_s", "segments"});
  const auto on_message = [&](const mcap::Channel& c, const mcap::Message& m) {
    bool ok = true;
    if (c.topic == topics::kPlantState.name) {
      ok = states.decode(types, c, m, run.states.emplace_back());
      if (!ok) run.states.pop_back();
    } else if (c.topic == topics::kDiagnostics.name) {
      ok = diagnostics.decode(types, c, m, run.diagnostics.emplace_back());
      if (!ok) run.diagnostics.pop_back();
    } else if (c.topic == topics::kBaseEstimate.name) {
      BaseEstimate e;
      ok = base_estimates.decode(types, c, m, e);
      if (ok && (!run.base_estimate || e.seq() >= run.base_estimate->seq())) run.base_estimate = e;
    } else if (c.topic == topics::kTrajectory.name) {
      TrajectoryPlan msg;
      ok = plan.decode(types, c, m, msg);
      if (ok) {
        try {
          run.plan = trajectory::from_message(msg);
        } catch (const std::invalid_argument& e) {
          throw std::runtime_error(fmt::format("{}: the recorded plan is unusable: {}", path, e.what()));
        }
        ++plans;
      }
    }
    if (!ok) ++undecodable;
  };
  try {
    run.info = mcap::read_file(path, [&](const mcap::Schema& s) { types.add(s); }, on_message);
  } catch (const mcap::McapError&) {
    throw;
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    throw std::runtime_error(what.rfind(path + ": ", 0) == 0 ? what : fmt::format("{}: {}", path, what));
  }
  if (undecodable > 0) throw std::runtime_error(fmt::format("{}: {} messages do not decode", path, undecodable));
  // A log of one graph: one writer of each topic the metrics read, and each seq once (a mixed log
  // has neither). Commands are not read: a stray command writer is the plant's to ignore.
  for (const auto& [name, sources] : run.info.metadata) {
    if (name != logger::kSourcesMetadata) continue;
    for (const char* topic : {topics::kPlantState.name, topics::kDiagnostics.name, topics::kTrajectory.name,
                              topics::kBaseEstimate.name}) {
      const auto it = sources.find(topic);
      if (it != sources.end() && it->second != "0" && it->second != "1")
        throw std::runtime_error(fmt::format("{}: {} had {} writers: the log mixes several graphs", path, topic, it->second));
    }
  }
  if (plans > 1) throw std::runtime_error(fmt::format("{}: {} trajectory plans recorded: the log mixes several graphs", path, plans));
  if (run.diagnostics.empty()) throw std::runtime_error(fmt::format("{}: no controller diagnostics recorded", path));
  sort_by_seq(run.states);
  sort_by_seq(run.diagnostics);
  require_unique_seqs(run.states, path, topics::kPlantState.name);
  require_unique_seqs(run.diagnostics, path, topics::kDiagnostics.name);
  run.law = run.diagnostics.front().law();
  if (run.plan && !run.plan->segments.empty()) {
    run.motion_end_s = run.plan->motion_end_s();
  } else {
    throw std::runtime_error(fmt::format("{}: no trajectory plan recorded (needed for the hold window)", path));
  }
  return run;
}

RunMetrics metrics_of(const RunLog& run) {
  std::vector<RunSample> samples;
  samples.reserve(run.diagnostics.size());
  // The plan's time span only: a real-time plant may have published states before the plan's origin.
  for (const ControllerDiagnostics& d : run.diagnostics)
    if (d.plan_time_s() >= 0) samples.push_back(run_sample(d));
  RunMetrics m = compute_metrics(samples, run.motion_end_s);
  if (!run.states.empty() && run.states.back().late_commands() > 0) m.late_periods = run.states.back().late_commands();
  return m;
}

FrictionFit identify_friction(const RunLog& run, const model::ModelParams& params) {
  // Normal equations per joint: d_i = sum(r_i q'_i) / sum(q'_i^2).
  model::Vec3 rq = model::Vec3::Zero(), qq = model::Vec3::Zero(), rr = model::Vec3::Zero();
  FrictionFit fit;
  for (std::size_t k = 1; k < run.states.size(); ++k) {
    const PlantState& s = run.states[k];
    if (s.seq() != run.states[k - 1].seq() + 1) continue;  // tau_applied belongs to the period before
    const model::Vec3 q(s.q()[0], s.q()[1], s.q()[2]), dq(s.dq()[0], s.dq()[1], s.dq()[2]);
    const model::Vec3 ddq(s.ddq()[0], s.ddq()[1], s.ddq()[2]);
    const model::Vec3 tau(s.tau_applied()[0], s.tau_applied()[1], s.tau_applied()[2]);
    model::Dynamics d;
    model::compute_dynamics(params, q, dq, d);
    const model::Vec3 residual = tau - d.H_m * ddq - d.H_bm.transpose() * s.base_ddx_m_s2() - d.c_m;
    rq += residual.cwiseProduct(dq);
    qq += dq.cwiseProduct(dq);
    rr += residual.cwiseProduct(residual);
    ++fit.samples;
  }
  constexpr double kMinExcitation_rad2_s = 1e-3;  // sum of q'^2 dt needed per joint
  const double dt = run.states.size() > 1 ? run.states[1].stamp_s() - run.states[0].stamp_s() : 0.0;
  for (int j = 0; j < 3; ++j) {
    if (!(qq[j] * dt > kMinExcitation_rad2_s))
      throw std::runtime_error(fmt::format("{}: joint {} hardly moves: no friction to identify", run.path, j + 1));
    fit.viscous_n_m_s_rad[j] = rq[j] / qq[j];
    fit.r_squared[j] = rr[j] > 0 ? fit.viscous_n_m_s_rad[j] * rq[j] / rr[j] : 1.0;
  }
  return fit;
}

std::string friction_yaml(const FrictionFit& fit, const std::string& source) {
  return controller::friction_model_yaml(
      fit.viscous_n_m_s_rad, fmt::format("Joint viscous friction identified from {} ({} periods; R^2 {:.4f} {:.4f} {:.4f})",
                                         source, fit.samples, fit.r_squared[0], fit.r_squared[1], fit.r_squared[2]));
}

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// A gnuplot double-quoted string (backslash escapes).
std::string gnuplot_string(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Literal text in an enhanced-mode label (a run named pivs_sr must not subscript its "s").
std::string literal(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '_' || c == '^' || c == '{' || c == '}' || c == '@' || c == '&' || c == '~') out += '\\';
    out += c;
  }
  return out;
}

struct Panel {
  std::string file, title, ylabel, xlabel = "t [s]";
  bool time_axis = true;
  bool log_y = false;
};

// The extent of panel (f)'s paths, over every run.
struct PathBounds {
  double x_min = INFINITY, x_max = -INFINITY, y_min = INFINITY, y_max = -INFINITY;
  void add(double x, double y) {
    x_min = std::min(x_min, x), x_max = std::max(x_max, x), y_min = std::min(y_min, y), y_max = std::max(y_max, y);
  }
};

// One data file per run: t q1 q2 q3 qdd1 qdd2 qdd3 x_b det e_x e_y tip_x tip_y com_x com_y.
std::string write_series(const RunLog& run, const model::ModelParams& params, const std::string& dir, std::size_t index,
                         PathBounds& bounds) {
  const std::string file = fmt::format("{}/run{}.tsv", dir, index);
  std::ofstream out(file);
  std::map<std::uint64_t, const PlantState*> state_by_seq;
  for (const PlantState& s : run.states) state_by_seq[s.seq()] = &s;
  for (const ControllerDiagnostics& d : run.diagnostics) {
    const auto it = state_by_seq.find(d.seq());
    if (it == state_by_seq.end()) continue;
    const PlantState& s = *it->second;
    const std::array<double, 3>& qdd = s.ddq();  // the plant's joint accelerations
    const model::Vec3 q(s.q()[0], s.q()[1], s.q()[2]);
    const model::Vec2 com = model::com_position(params, s.base_x_m(), q);
    bounds.add(d.x()[0], d.x()[1]);
    bounds.add(com.x(), com.y());
    out << fmt::format("{:.6f}\t{:.6f}\t{:.6f}\t{:.6f}\t{:.6g}\t{:.6g}\t{:.6g}\t{:.6g}\t{:.6g}\t{:.6g}\t{:.6g}\t{:.8f}\t{:.8f}\t{:.8f}\t{:.8f}\n",
                       d.plan_time_s(), q[0] * kRadToDeg, q[1] * kRadToDeg, q[2] * kRadToDeg, qdd[0], qdd[1], qdd[2],
                       s.base_x_m() * 1e3, d.det_jjt(), d.tip_error()[0] * 1e3, d.tip_error()[1] * 1e3, d.x()[0],
                       d.x()[1], com.x(), com.y());
  }
  return file;
}

}  // namespace

double axis_tick_step(double range, int max_ticks) {
  const double raw = range / std::max(1, max_ticks);
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (m * decade >= raw * (1 - 1e-12)) return m * decade;
  return 10 * decade;
}

std::vector<std::string> plot_runs(const std::vector<RunLog>& runs, const model::ModelParams& params,
                                   const std::string& out_dir) {
  if (runs.empty()) throw std::invalid_argument("no runs to plot");
  std::filesystem::create_directories(out_dir);
  const TempDir tmp_dir("trep_plot");
  const std::string& tmp = tmp_dir.path();
  std::vector<std::string> data;
  PathBounds bounds;
  for (std::size_t i = 0; i < runs.size(); ++i) data.push_back(write_series(runs[i], params, tmp, i, bounds));
  // Panel (f) keeps the paths' true aspect (size ratio -1), so a narrow path gets a narrow plot:
  // its tick steps follow the pixels each axis gets (about 700 x 480 here, ~70 px a label).
  std::string path_tics;
  if (bounds.x_max > bounds.x_min && bounds.y_max > bounds.y_min) {
    const double x_range = bounds.x_max - bounds.x_min, y_range = bounds.y_max - bounds.y_min;
    const double x_px = std::min(700.0, 480.0 * x_range / y_range), y_px = std::min(480.0, 700.0 * y_range / x_range);
    path_tics = fmt::format("set xtics {:.10g}\nset ytics {:.10g}\n", axis_tick_step(x_range, std::max(1, static_cast<int>(x_px / 70))),
                            axis_tick_step(y_range, std::max(1, static_cast<int>(y_px / 35))));
  }

  const std::vector<Panel> panels = {
      {"fig6a_joint_angles.png", "(a) Joint angles", "q [deg]"},
      {"fig6b_joint_accelerations.png", "(b) Joint accelerations", "q'' [rad/s^2]"},
      {"fig6c_base_displacement.png", "(c) Base displacement", "x_b [mm]"},
      {"fig6d_det_jjt.png", "(d) det(J J^T)", "det(J J^T) [m^4]", "t [s]", true, true},
      {"fig6e_tip_error.png", "(e) Tip error (inertial frame)", "x_d - x [mm]"},
      {"fig6f_paths.png", "(f) Tip and centre-of-mass paths", "Y [m]", "X [m]", false},
  };
  std::string script = "set terminal pngcairo size 900,560 enhanced font 'Sans,10'\nset grid\nset key outside right top\n";
  std::vector<std::string> written;
  const char* dash[] = {"1", "2", "4", "5"};
  for (const Panel& p : panels) {
    const std::string file = (std::filesystem::path(out_dir) / p.file).string();
    written.push_back(file);
    script += fmt::format("set output {}\nset title {}\nset xlabel {}\nset ylabel {}\n", gnuplot_string(file), gnuplot_string(p.title),
                          gnuplot_string(p.xlabel), gnuplot_string(p.ylabel));
    script += p.log_y ? "set logscale y\n" : "unset logscale y\n";
    script += "unset arrow\n";
    if (p.time_axis) {
      // The near-singular pass and the end of the circle.
      script += "set arrow from 1.25, graph 0 to 1.25, graph 1 nohead dt 3 lc rgb 'gray40'\n";
      script += "set arrow from 3.0, graph 0 to 3.0, graph 1 nohead dt 3 lc rgb 'gray40'\n";
      script += "set size ratio 0\nset xtics autofreq\nset ytics autofreq\n";
    } else {
      script += "set size ratio -1\n" + path_tics;
    }
    std::vector<std::string> plots;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const std::string& law = runs[i].law;
      const std::string dt = dash[i % 4];
      auto line = [&](int column_x, int column_y, const std::string& label, const std::string& color) {
        plots.push_back(fmt::format("{} using {}:{} with lines lw 1.5 dt {} lc rgb '{}' title {}", gnuplot_string(data[i]),
                                    column_x, column_y, dt, color, gnuplot_string(literal(law) + " " + label)));
      };
      const char* joint_colors[] = {"#1f77b4", "#d62728", "#2ca02c"};
      const char* run_colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd"};
      if (p.file == "fig6a_joint_angles.png") {
        for (int j = 0; j < 3; ++j) line(1, 2 + j, fmt::format("q{}", j + 1), joint_colors[j]);
      } else if (p.file == "fig6b_joint_accelerations.png") {
        for (int j = 0; j < 3; ++j) line(1, 5 + j, fmt::format("q''{}", j + 1), joint_colors[j]);
      } else if (p.file == "fig6c_base_displacement.png") {
        line(1, 8, "x_b", run_colors[i % 4]);
      } else if (p.file == "fig6d_det_jjt.png") {
        line(1, 9, "det", run_colors[i % 4]);
      } else if (p.file == "fig6e_tip_error.png") {
        line(1, 10, "e_x", joint_colors[0]);
        line(1, 11, "e_y", joint_colors[1]);
      } else {
        line(12, 13, "tip", joint_colors[0]);
        line(14, 15, "CoM", joint_colors[1]);
      }
    }
    script += "plot " + fmt::format("{}", fmt::join(plots, ", \\\n     ")) + "\n";
  }
  const std::string script_file = tmp + "/fig6.gp";
  std::ofstream(script_file) << script;
  int status = -1;
  {
    ChildProcess gnuplot("gnuplot", {"/usr/bin/gnuplot", script_file}, {}, tmp + "/gnuplot.out", tmp + "/gnuplot.err");
    status = gnuplot.wait_for(std::chrono::seconds(60)).value_or(-1);
  }
  std::string err;  // gnuplot's last words name the problem
  {
    std::ifstream in(tmp + "/gnuplot.err");
    for (std::string line; std::getline(in, line);)
      if (line.find_first_not_of(" \t^") != std::string::npos) err = line;
  }
  if (status != 0) throw std::runtime_error(fmt::format("gnuplot failed ({}): {}", ChildProcess::describe(status), err));
  return written;
}

}  // namespace trep::experiment
