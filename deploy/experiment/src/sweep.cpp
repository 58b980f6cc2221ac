#include "trep/experiment/sweep.hpp"

#include <fmt/format.h>
#include <sched.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "trep/components/dds.hpp"
#include "trep/components/process.hpp"
#include "trep/components/realtime.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/controller/pivs.hpp"
#include "trep/experiment/runner.hpp"
#include "trep/model/model.hpp"

namespace trep::experiment {
namespace {

using Clock = std::chrono::steady_clock;
using json = nlohmann::ordered_json;

constexpr int kMaxDomainId = 232;  // as --domain: Fast DDS's port rules
// A variant's launcher stops its graph within two stop waves of 3 s each after SIGTERM.
constexpr std::chrono::milliseconds kVariantStopGrace{10000};

enum class Outcome { Waiting, Running, Ok, Failed, Interrupted };

const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::Waiting: return "not run";
    case Outcome::Running: return "running";
    case Outcome::Ok: return "ok";
    case Outcome::Failed: return "failed";
    case Outcome::Interrupted: return "interrupted";
  }
  return "unknown";
}

struct VariantResult {
  Outcome outcome = Outcome::Waiting;
  std::optional<json> metrics;  // its metrics.json's entry, as its launcher wrote it
  std::string error;
  double wall_s = 0;
};

std::string describe(const SweepVariant& v) {
  std::string text = v.name + " (law " + v.law;
  if (v.radius_m) text += fmt::format(", radius_m {}", *v.radius_m);
  if (v.friction_scale) text += fmt::format(", friction_scale {}", *v.friction_scale);
  return text + ")";
}

// The variants' results and the one progress line: rewritten in place on a terminal, a plain line
// per change otherwise (a log file or a pipe).
class SweepBoard {
 public:
  explicit SweepBoard(std::size_t variants) : results_(variants), tty_(isatty(STDOUT_FILENO) == 1) {}

  void started(std::size_t k) {
    std::lock_guard<std::mutex> lock(mutex_);
    results_[k].outcome = Outcome::Running;
    print_progress();
  }
  void finished(std::size_t k, VariantResult result) {
    std::lock_guard<std::mutex> lock(mutex_);
    results_[k] = std::move(result);
    print_progress();
  }
  // Ends the progress line; the results, for the summary.
  std::vector<VariantResult> close() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (tty_ && !last_line_.empty()) std::printf("\n");
    std::fflush(stdout);
    return results_;
  }

 private:
  void print_progress() {
    std::size_t done = 0, running = 0, failed = 0;
    for (const VariantResult& r : results_) {
      done += r.outcome == Outcome::Ok || r.outcome == Outcome::Failed || r.outcome == Outcome::Interrupted;
      running += r.outcome == Outcome::Running;
      failed += r.outcome == Outcome::Failed;
    }
    const std::string line = fmt::format("sweep: {}/{} done{}, {} running", done, results_.size(),
                                         failed > 0 ? fmt::format(" ({} failed)", failed) : "", running);
    if (line == last_line_) return;
    last_line_ = line;
    if (tty_) {
      std::printf("\r\033[K%s", line.c_str());
    } else {
      std::printf("%s\n", line.c_str());
    }
    std::fflush(stdout);
  }

  std::mutex mutex_;
  std::vector<VariantResult> results_;
  const bool tty_;
  std::string last_line_;
};

json optional_number(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

// The circle's radius of a variant's run, for the table; none for a plan file.
std::optional<double> radius_of(const deploy::LaunchConfig& variant_config, const model::TrepModel& model) {
  if (!variant_config.plan_file.empty()) return std::nullopt;
  return variant_config.radius_m.value_or(model.circle.radius_m);
}

void print_table(const std::vector<SweepVariant>& variants, const std::vector<deploy::LaunchConfig>& configs,
                 const std::vector<VariantResult>& results, const model::TrepModel& model) {
  std::printf("%-7s %-14s %10s %9s %10s %12s %10s %11s %12s %8s  %s\n", "variant", "law", "radius[m]", "friction",
              "max|x_b|", "hold RMS x_b", "max tip", "final tip", "min det", "wall", "result");
  std::printf("%-7s %-14s %10s %9s %10s %12s %10s %11s %12s %8s\n", "", "", "", "scale", "[mm]", "[mm]", "err [mm]",
              "err [mm]", "JJ^T [m^4]", "[s]");
  for (std::size_t k = 0; k < variants.size(); ++k) {
    const SweepVariant& v = variants[k];
    const VariantResult& r = results[k];
    const std::optional<double> radius = radius_of(configs[k], model);
    const std::string radius_text = radius ? fmt::format("{:.4f}", *radius) : "plan";
    const std::string scale_text = v.friction_scale ? fmt::format("{:g}", *v.friction_scale) : "-";
    if (r.metrics) {
      const json& m = *r.metrics;
      auto mm = [&](const char* key) { return m.at(key).get<double>() * 1e3; };
      std::printf("%-7s %-14s %10s %9s %10.3f %12.4f %10.3f %11.4f %12.3e %8.1f  %s\n", v.name.c_str(), v.law.c_str(),
                  radius_text.c_str(), scale_text.c_str(), mm("max_abs_base_x_m"), mm("hold_rms_base_x_m"),
                  mm("max_tip_error_m"), mm("final_tip_error_m"), m.at("min_det_jjt").get<double>(), r.wall_s,
                  outcome_name(r.outcome));
    } else {
      std::printf("%-7s %-14s %10s %9s %10s %12s %10s %11s %12s %8s  %s\n", v.name.c_str(), v.law.c_str(),
                  radius_text.c_str(), scale_text.c_str(), "-", "-", "-", "-", "-",
                  r.outcome == Outcome::Waiting ? "-" : fmt::format("{:.1f}", r.wall_s).c_str(), outcome_name(r.outcome));
    }
  }
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// A launcher's one-line error ("trep_launch: error: ...") from its output, without the prefix.
std::string launcher_error(const std::string& log_file, int status) {
  std::ifstream in(log_file);
  const std::string prefix = "trep_launch: error: ";
  std::string error;
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) error = line.substr(prefix.size());
  return error.empty() ? "its launcher ended with " + ChildProcess::describe(status) + " (see " + log_file + ")" : error;
}

// Pins the calling thread, and so every process it starts from now on, to `cpu`.
void pin_this_thread(int cpu) {
  try {
    pin_to_cpus({cpu});
  } catch (const std::invalid_argument& e) {
    spdlog::warn("cannot pin a sweep job to CPU {}: {}", cpu, e.what());
  }
}

// One variant through a launcher of its own (its process shares nothing with the other variants'):
// waits for it, and on Ctrl-C stops it, which stops its graph.
VariantResult run_variant(const std::vector<std::string>& argv, const ChildProcess::Env& env, const deploy::LaunchConfig& c) {
  VariantResult result;
  std::filesystem::create_directories(c.output_dir);
  const std::string log = (std::filesystem::path(c.output_dir) / "launcher.log").string();
  ChildProcess launcher("launcher", argv, env, log, log);
  std::optional<int> status;
  while (!(status = launcher.poll())) {
    if (Shutdown::wait_for(std::chrono::milliseconds(20))) {
      launcher.send_signal(SIGTERM);
      status = launcher.wait_for(kVariantStopGrace);
      if (!status) status = launcher.stop(std::chrono::milliseconds(0));
    }
  }
  if (*status == 0) {
    std::ifstream in(std::filesystem::path(c.output_dir) / "metrics.json");
    result.metrics = json::parse(in).at(c.runs.front().name);
    result.outcome = Outcome::Ok;
  } else {
    result.outcome = Shutdown::requested() ? Outcome::Interrupted : Outcome::Failed;
    result.error = launcher_error(log, *status);
  }
  return result;
}

}  // namespace

std::vector<SweepVariant> sweep_variants(const deploy::SweepSpec& sweep) {
  std::vector<SweepVariant> variants;
  const std::vector<std::optional<double>> radii =
      sweep.radii_m.empty() ? std::vector<std::optional<double>>{std::nullopt}
                            : std::vector<std::optional<double>>(sweep.radii_m.begin(), sweep.radii_m.end());
  for (const std::string& law : sweep.laws) {
    const bool scaled = !sweep.friction.empty() && controller::uses_friction_model(controller::parse_law(law));
    std::vector<std::optional<double>> scales = {std::nullopt};
    if (scaled)
      scales = sweep.friction_scales.empty()
                   ? std::vector<std::optional<double>>{1.0}
                   : std::vector<std::optional<double>>(sweep.friction_scales.begin(), sweep.friction_scales.end());
    for (const std::optional<double>& radius : radii)
      for (const std::optional<double>& scale : scales)
        variants.push_back({"v" + std::to_string(variants.size()), law, radius, scale});
  }
  return variants;
}

deploy::LaunchConfig variant_config(const deploy::LaunchConfig& config, const SweepVariant& variant) {
  deploy::LaunchConfig c = config;
  c.sweep.reset();
  c.graph = config.graph + "-" + variant.name;
  if (const std::string problem = dds::graph_id_problem(c.graph); !problem.empty())
    throw std::invalid_argument(fmt::format("graph: the sweep's variant graph id '{}' is not valid: {}", c.graph, problem));
  c.output_dir = (std::filesystem::path(config.output_dir) / variant.name).string();
  c.process_log_dir = c.output_dir;
  if (variant.radius_m) c.radius_m = variant.radius_m;
  deploy::RunSpec run;
  run.law = run.name = variant.law;
  if (variant.friction_scale) {
    run.friction = config.sweep->friction;
    run.friction_scale = *variant.friction_scale;
  }
  c.runs = {run};
  c.plots = false;
  c.plot_runs.clear();
  c.identify_friction_from.clear();
  return c;
}

unsigned available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return static_cast<unsigned>(CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

int run_sweep_variant(const deploy::LaunchConfig& config, std::size_t k, int domain_id) {
  if (!config.sweep) throw std::invalid_argument("--sweep-variant: the deploy config has no sweep");
  const std::vector<SweepVariant> variants = sweep_variants(*config.sweep);
  if (k >= variants.size())
    throw std::invalid_argument(fmt::format("--sweep-variant: {} is not a variant (the sweep has {})", k, variants.size()));
  deploy::LaunchConfig c = variant_config(config, variants[k]);
  c.domain_id = domain_id;
  return run_experiment(c);
}

int run_sweep(const deploy::LaunchConfig& config, unsigned jobs, const std::vector<std::string>& launcher_argv) {
  if (!config.sweep) throw std::invalid_argument("the deploy config has no sweep");
  const std::vector<SweepVariant> variants = sweep_variants(*config.sweep);
  std::vector<deploy::LaunchConfig> configs;
  for (const SweepVariant& v : variants) configs.push_back(variant_config(config, v));
  const model::TrepModel model = model::load_model(config.model_file);
  if (deploy::plant_process(config.plant).hardware && jobs > 1) {
    // One robot (or emulated robot) at a time: hardware variants take turns.
    spdlog::warn("plant {}: the variants run one at a time", config.plant);
    jobs = 1;
  }
  jobs = std::max(1u, std::min<unsigned>(jobs, static_cast<unsigned>(variants.size())));
  // One domain per job: a process killed in one graph can leave its domain's shared-memory ports
  // unusable for the other graphs there (their discovery stalled), so concurrent graphs share none.
  const int last_domain = config.domain_id + static_cast<int>(jobs) - 1;
  if (last_domain > kMaxDomainId)
    throw std::invalid_argument(fmt::format("--jobs: {} variants at a time use the domains {}..{}, beyond {}", jobs,
                                            config.domain_id, last_domain, kMaxDomainId));
  std::filesystem::create_directories(config.output_dir);
  for (int domain = config.domain_id; domain <= last_domain; ++domain)
    if (const std::size_t removed = remove_dead_ports(domain))
      spdlog::info("removed {} shared-memory port files of domain {} that no live process holds", removed, domain);
  std::printf("sweep: %zu variant%s, %u at a time on domains %d..%d, graphs %s-v0..v%zu, output %s\n", variants.size(),
              variants.size() == 1 ? "" : "s", jobs, config.domain_id, last_domain, config.graph.c_str(),
              variants.size() - 1, config.output_dir.c_str());
  std::fflush(stdout);

  SweepBoard board(variants.size());
  std::atomic<std::size_t> next{0};
  std::vector<int> domains(variants.size(), -1);
  // A job's graph on a core of its own: a lockstep run is one chain of wake-ups that is as fast on
  // one core as on two, and graphs that share cores wait for each other's time slices.
  const std::vector<int> cpus = allowed_cpus();
  auto work = [&](int domain, unsigned job) {
    if (jobs > 1 && !cpus.empty()) pin_this_thread(cpus[job % cpus.size()]);
    for (std::size_t k = next++; k < variants.size() && !Shutdown::requested(); k = next++) {
      configs[k].domain_id = domains[k] = domain;
      board.started(k);
      const auto t0 = Clock::now();
      VariantResult result;
      try {
        std::vector<std::string> argv = launcher_argv;
        argv.insert(argv.end(), {"--sweep-variant", std::to_string(k), "--sweep-domain", std::to_string(domain)});
        result = run_variant(argv, {{"TREP_GRAPH", config.graph}}, configs[k]);
      } catch (const std::exception& e) {
        result.outcome = Outcome::Failed;
        result.error = e.what();
      }
      result.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      board.finished(k, std::move(result));
    }
  };
  const auto started = Clock::now();
  std::vector<std::thread> workers;
  for (unsigned j = 0; j < jobs; ++j) workers.emplace_back(work, config.domain_id + static_cast<int>(j), j);
  for (std::thread& w : workers) w.join();
  const double wall_s = std::chrono::duration<double>(Clock::now() - started).count();
  const std::vector<VariantResult> results = board.close();

  print_table(variants, configs, results, model);
  json variants_json = json::array();
  json by_name = json::object();
  std::vector<std::string> failed;
  std::size_t completed = 0;
  for (std::size_t k = 0; k < variants.size(); ++k) {
    const SweepVariant& v = variants[k];
    const VariantResult& r = results[k];
    json entry = {{"name", v.name},
                  {"law", v.law},
                  {"radius_m", optional_number(radius_of(configs[k], model))},
                  {"friction_scale", optional_number(v.friction_scale)},
                  {"graph", configs[k].graph},
                  {"domain_id", domains[k] < 0 ? json(nullptr) : json(domains[k])},
                  {"output_dir", configs[k].output_dir},
                  {"result", outcome_name(r.outcome)},
                  {"wall_s", r.wall_s}};
    if (!r.error.empty()) entry["error"] = r.error;
    if (r.metrics) {
      entry["metrics"] = *r.metrics;
      by_name[v.name] = *r.metrics;
      ++completed;
    }
    if (r.outcome == Outcome::Failed) failed.push_back(v.name);
    variants_json.push_back(entry);
  }
  const bool interrupted = Shutdown::requested();
  const json sweep_json = {{"sweep",
                            {{"laws", config.sweep->laws},
                             {"radius_m", config.sweep->radii_m},
                             {"friction_scale", config.sweep->friction_scales},
                             {"friction", config.sweep->friction},
                             {"domains", {config.domain_id, last_domain}},
                             {"graph", config.graph},
                             {"jobs", jobs},
                             {"wall_s", wall_s},
                             {"variants", variants.size()},
                             {"completed", completed},
                             {"failed", failed},
                             {"interrupted", interrupted}}},
                           {"variants", variants_json}};
  const std::filesystem::path out(config.output_dir);
  write_text(out / "sweep.json", sweep_json.dump(2) + "\n");
  write_text(out / "metrics.json", by_name.dump(2) + "\n");
  std::printf("sweep: %zu of %zu variants in %.1f s wall, %u at a time; %s and %s\n", completed, variants.size(), wall_s,
              jobs, (out / "sweep.json").c_str(), (out / "metrics.json").c_str());
  std::fflush(stdout);
  for (std::size_t k = 0; k < variants.size(); ++k)
    if (results[k].outcome == Outcome::Failed)
      std::fprintf(stderr, "sweep: variant %s failed: %s\n", describe(variants[k]).c_str(), results[k].error.c_str());
  if (interrupted) {
    spdlog::warn("interrupted: every running variant's graph was stopped; {} of {} variants completed", completed,
                 variants.size());
    return 130;
  }
  return failed.empty() ? 0 : 1;
}

}  // namespace trep::experiment
