#include "trep/experiment/runner.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "trep/components/shm_files.hpp"
#include "trep/controller/friction_model.hpp"
#include "trep/deploy/supervisor.hpp"
#include "trep/experiment/metrics.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/model/model.hpp"

namespace trep::experiment {
namespace {

// The friction model file a run's controller loads ("" for none), scaled into the output folder.
std::string friction_file_for(const deploy::RunSpec& run, const std::string& identified_file, const std::string& output_dir) {
  if (run.friction.empty()) return "";
  const std::string source = run.friction == "identified" ? identified_file : run.friction;
  if (run.friction_scale == 1.0) return source;
  const controller::FrictionModel base = controller::load_friction_model(source);
  const std::string scaled = (std::filesystem::path(output_dir) / ("friction_" + run.name + ".yaml")).string();
  std::ofstream(scaled) << controller::friction_model_yaml(base.viscous_n_m_s_rad * run.friction_scale,
                                                          fmt::format("{} scaled by {}", source, run.friction_scale));
  return scaled;
}

void print_summary(const std::string& law, const RunMetrics& m) {
  std::printf(
      "%-14s max|x_b| %.3f mm | hold RMS x_b %.4f mm (max %.4f mm) | max tip error %.3f mm | final %.4f mm | "
      "min det(JJ^T) %.3e m^4 at %.3f s | max|tau| [%.2f %.2f %.2f] N m\n",
      law.c_str(), m.max_abs_base_x_m * 1e3, m.hold_rms_base_x_m * 1e3, m.hold_max_abs_base_x_m * 1e3,
      m.max_tip_error_m * 1e3, m.final_tip_error_m * 1e3, m.min_det_jjt, m.t_min_det_jjt_s, m.max_abs_tau_nm[0],
      m.max_abs_tau_nm[1], m.max_abs_tau_nm[2]);
  if (m.safe_stop_t_s) std::printf("%-14s the plant held its safe stop from t = %.3f s\n", law.c_str(), *m.safe_stop_t_s);
  if (m.late_periods) std::printf("%-14s %llu late periods (the previous command held)\n", law.c_str(),
                                  static_cast<unsigned long long>(*m.late_periods));
  std::fflush(stdout);
}

}  // namespace

int run_experiment(const deploy::LaunchConfig& config) {
  const model::TrepModel model = model::load_model(config.model_file);
  std::filesystem::create_directories(config.output_dir);
  if (const std::size_t removed = remove_dead_ports(config.domain_id))
    spdlog::info("removed {} shared-memory port files of domain {} that no live process holds", removed, config.domain_id);
  std::vector<std::pair<std::string, RunMetrics>> results;
  std::vector<RunLog> logs;
  const std::string identified_file = (std::filesystem::path(config.output_dir) / "friction.yaml").string();
  for (const deploy::RunSpec& run : config.runs) {
    spdlog::info("run '{}' ({}): domain {}, graph {}, clock {}, plant {}", run.name, run.law, config.domain_id,
                 config.graph, deploy::run_clock(config, run), config.plant);
    try {
      const std::string friction = friction_file_for(run, identified_file, config.output_dir);
      const deploy::GraphRun r = deploy::run_graph(config, model, run, friction);
      std::vector<RunSample> samples;
      for (const ControllerDiagnostics& d : r.diagnostics) samples.push_back(run_sample(d));
      const RunMetrics live_metrics = compute_metrics(samples, r.motion_end_s);
      RunMetrics metrics = live_metrics;
      if (!r.log_file.empty()) {
        // metrics.json comes from the log; it must agree with what the launcher saw live.
        logs.push_back(load_run(r.log_file));
        metrics = metrics_of(logs.back());
        RunMetrics live = live_metrics;
        live.late_periods = metrics.late_periods;  // only the log has the plant's states
        if (metrics_json({{run.name, metrics}}) != metrics_json({{run.name, live}}))
          throw std::runtime_error(fmt::format("the metrics of {} differ from the live ones: samples lost", r.log_file));
        const std::optional<BaseEstimate>& e = logs.back().base_estimate;
        if (e && e->valid())
          std::printf("%s: base estimate %.4f Hz, damping ratio %.4f (K_b %.1f N/m, D_b %.3f N s/m; model %.4f Hz)\n",
                      run.name.c_str(), e->natural_frequency_hz(), e->damping_ratio(), e->stiffness_n_m(),
                      e->damping_n_s_m(),
                      std::sqrt(model.params.base_stiffness_n_m / model.params.total_mass_kg()) / (2 * M_PI));
        if (run.name == config.identify_friction_from) {
          const FrictionFit fit = identify_friction(logs.back(), model.params);
          std::ofstream(identified_file) << friction_yaml(fit, r.log_file);
          std::printf("friction identified from %s: [%.5f %.5f %.5f] N m s/rad -> %s\n", r.log_file.c_str(),
                      fit.viscous_n_m_s_rad[0], fit.viscous_n_m_s_rad[1], fit.viscous_n_m_s_rad[2],
                      identified_file.c_str());
        }
      }
      results.emplace_back(run.name, metrics);
    } catch (const deploy::RunInterrupted&) {
      spdlog::warn("interrupted: the graph was stopped");
      return 130;
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("run '{}': {}", run.name, e.what()));
    }
    print_summary(run.name, results.back().second);
  }
  const std::string path = (std::filesystem::path(config.output_dir) / "metrics.json").string();
  std::ofstream out(path);
  out << metrics_json(results);
  if (!out) throw std::runtime_error("cannot write " + path);
  std::printf("metrics written to %s\n", path.c_str());
  std::vector<RunLog> plotted;
  for (std::size_t i = 0; i < logs.size(); ++i) {
    const std::string& name = config.runs[i].name;
    if (config.plot_runs.empty() || std::find(config.plot_runs.begin(), config.plot_runs.end(), name) != config.plot_runs.end())
    {
      plotted.push_back(logs[i]);
      plotted.back().law = name;  // the legend names the run (variants of one law differ)
    }
  }
  if (config.plots && !plotted.empty()) {
    const std::vector<std::string> panels = plot_runs(plotted, model.params, config.output_dir);
    std::printf("Fig. 6 panels: %s\n", fmt::format("{}", fmt::join(panels, ", ")).c_str());
  }
  return 0;
}

}  // namespace trep::experiment
