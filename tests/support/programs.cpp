#include "programs.hpp"

#include <optional>
#include <dirent.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace trep::test_support {

std::string binary(const std::string& relative) { return std::string(TREP_BINARY_DIR) + "/" + relative; }
std::string source(const std::string& relative) { return std::string(TREP_SOURCE_DIR) + "/" + relative; }

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_file(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

ProgramResult run_program(const std::vector<std::string>& argv, const ChildProcess::Env& env,
                          std::chrono::seconds timeout) {
  TempDir dir;
  ProgramResult r;
  {
    ChildProcess child("program", argv, env, dir.file("out"), dir.file("err"));
    const auto status = child.wait_for(timeout);
    r.status = status ? *status : -1;
    if (!status) child.stop(std::chrono::milliseconds(3000));
  }
  r.out = read_file(dir.file("out"));
  r.err = read_file(dir.file("err"));
  return r;
}

std::vector<std::string> launcher_argv(const std::string& out_dir, int domain,
                                       const std::vector<std::string>& extra_flags, const std::string& config) {
  std::vector<std::string> argv = {binary("deploy/trep_launch"), "--config",
                                   config.empty() ? source("deploy/scenario.yaml") : config,
                                   "--bin-dir", TREP_BINARY_DIR, "--out", out_dir,
                                   "--domain", std::to_string(domain)};
  argv.insert(argv.end(), extra_flags.begin(), extra_flags.end());
  return argv;
}

pid_t wait_for_process(int domain, const std::string& name) {
  return wait_for_process_with_env("TREP_DOMAIN=" + std::to_string(domain), name);
}

pid_t wait_for_process_with_env(const std::string& needle, const std::string& name) {
  for (int i = 0; i < 800; ++i) {
    for (pid_t p : processes_with_env(needle)) {
      std::string comm = read_file("/proc/" + std::to_string(p) + "/comm");
      while (!comm.empty() && comm.back() == '\n') comm.pop_back();
      if (comm == name) return p;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  return 0;
}

std::string write_line_and_hold_config(const TempDir& dir, int hold_s) {
  write_file(dir.file("hold.yaml"), "name: hold\nsegments:\n  - line: {to: [-0.19, 0.31], duration_s: 2}\n  - hold: {duration_s: " +
                                        std::to_string(hold_s) + "}\n");
  std::string config = read_file(source("deploy/scenario.yaml"));
  config.replace(config.find("trajectory:\n"), 12, "trajectory:\n  plan: " + dir.file("hold.yaml") + "\n");
  write_file(dir.file("deploy.yaml"), config);
  return dir.file("deploy.yaml");
}

std::string write_deploy_config(const TempDir& dir, const std::string& body, const std::string& name) {
  write_file(dir.file(name), "model: " + source("model/trep_r.yaml") + "\nqos: " + source("deploy/qos.xml") +
                                 "\nplots: false\n" + body);
  return dir.file(name);
}

const char* const kEveryLawRuns = R"(runs:
  - {law: pivs}
  - {law: pinv}
  - {law: pivs_velocity}
  - {law: pinv_velocity}
  - {law: scvs}
  - {law: pivs_sr, friction: identified}
friction_identification: {from_run: pivs}
)";

ScenarioRun run_scenario(int domain, const std::vector<std::string>& extra_flags, const std::string& config,
                         const std::string& out_dir) {
  std::optional<TempDir> temp;
  if (out_dir.empty()) temp.emplace();
  const std::string out = out_dir.empty() ? temp->path() : out_dir;
  ScenarioRun run;
  run.result = run_program(launcher_argv(out, domain, extra_flags, config), {}, std::chrono::seconds(300));
  run.metrics_text = read_file(out + "/metrics.json");
  return run;
}

BackgroundLaunch::BackgroundLaunch(int domain, const std::vector<std::string>& extra_flags, const std::string& config)
    : launcher("trep_launch", launcher_argv(out.path(), domain, extra_flags, config), {}, out.file("out"), out.file("err")) {}

namespace {
std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, sep)) out.push_back(cell);
  return out;
}
}  // namespace

Csv parse_csv(const std::string& text) {
  Csv csv;
  std::stringstream ss(text);
  std::string line;
  if (std::getline(ss, line)) csv.columns = split(line, ',');
  while (std::getline(ss, line))
    if (!line.empty()) csv.rows.push_back(split(line, ','));
  return csv;
}

double Csv::number(std::size_t row, const std::string& column) const {
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] != column) continue;
    const std::string& cell = rows.at(row).at(c);
    if (cell == "true") return 1;
    if (cell == "false") return 0;
    return std::stod(cell);
  }
  throw std::out_of_range("no column " + column);
}

std::vector<pid_t> processes_on_domain(int domain) { return processes_with_env("TREP_DOMAIN=" + std::to_string(domain)); }

std::vector<pid_t> processes_of_graph(const std::string& graph) { return processes_with_env("TREP_GRAPH=" + graph); }

std::vector<pid_t> processes_with_env(const std::string& needle) {
  std::vector<pid_t> found;
  DIR* proc = opendir("/proc");
  if (proc == nullptr) return found;
  while (dirent* e = readdir(proc)) {
    const pid_t pid = static_cast<pid_t>(std::atoi(e->d_name));
    if (pid <= 0 || pid == getpid()) continue;
    std::ifstream in(std::string("/proc/") + e->d_name + "/environ", std::ios::binary);
    std::string entry;
    while (std::getline(in, entry, '\0')) {
      if (entry == needle) {
        // A zombie already exited: only its parent's wait is missing.
        std::ifstream stat(std::string("/proc/") + e->d_name + "/stat");
        std::string pid_text, comm, state;
        stat >> pid_text >> comm >> state;
        if (state != "Z") found.push_back(pid);
        break;
      }
    }
  }
  closedir(proc);
  return found;
}

void clean_shm_of_domain(int domain) {
  // Not `fastdds shm clean`: it removes the segment of a participant another test is creating.
  trep::remove_zombie_segments();
  for (const std::string& f : trep::shm_port_files(domain)) std::filesystem::remove(f);
}

}  // namespace trep::test_support
