#pragma once
// Running the project's programs from tests: exit status and captured output, temp folders,
// and the leftovers a test must not leave (processes of its DDS domain).
#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

#include "trep/components/process.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/temp_dir.hpp"

namespace trep::test_support {

struct ProgramResult {
  int status = -1;          // exit code, 128 + signal, or -1 if it had to be killed on timeout
  std::string out;
  std::string err;
};

using trep::TempDir;

std::string binary(const std::string& relative);  // under the build tree
std::string source(const std::string& relative);  // under the source tree
std::string read_file(const std::string& path);
void write_file(const std::string& path, const std::string& text);

ProgramResult run_program(const std::vector<std::string>& argv, const ChildProcess::Env& env = {},
                          std::chrono::seconds timeout = std::chrono::seconds(120));

// The launcher with a deploy config (default: the repo's scenario), the build's programs, `out_dir` and `domain`.
std::vector<std::string> launcher_argv(const std::string& out_dir, int domain,
                                       const std::vector<std::string>& extra_flags = {},
                                       const std::string& config = "");

// The first process on `domain` named `name` (its comm), waiting up to 20 s; 0 if none appeared.
pid_t wait_for_process(int domain, const std::string& name);
// The same among processes with `needle` (NAME=value) in their environment.
pid_t wait_for_process_with_env(const std::string& needle, const std::string& name);

// The repo's scenario config with a short line then a `hold_s` hold instead of the circle (the
// line moves the joints enough for the friction fit), written into `dir`; returns its path.
std::string write_line_and_hold_config(const TempDir& dir, int hold_s);

// A deploy config of the repo's model and QoS, without plots, plus `body` (its runs and other keys),
// written to <dir>/<name>; returns its path.
std::string write_deploy_config(const TempDir& dir, const std::string& body, const std::string& name = "deploy.yaml");

// `runs:` of every law of the controller, pivs_sr with the friction identified from the pivs run.
extern const char* const kEveryLawRuns;

// One run of the launcher with `config` (default: the repo's scenario) on `domain`, into `out_dir`
// (default: a temp folder).
struct ScenarioRun {
  ProgramResult result;
  std::string metrics_text;  // metrics.json, empty if none was written
};
ScenarioRun run_scenario(int domain, const std::vector<std::string>& extra_flags = {}, const std::string& config = "",
                         const std::string& out_dir = "");

// A launcher with the repo's scenario config running in the background, for tests that stop or
// kill something mid-run; its stdout and stderr go to files in `out`.
struct BackgroundLaunch {
  BackgroundLaunch(int domain, const std::vector<std::string>& extra_flags, const std::string& config = "");
  std::string err() const { return read_file(out.file("err")); }
  TempDir out;
  ChildProcess launcher;
};

// A CSV with a header row, as `trep-log export` prints it.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  // The cell of `row` under `column` as a number (true/false as 1/0); throws std::out_of_range.
  double number(std::size_t row, const std::string& column) const;
};
Csv parse_csv(const std::string& text);

// Processes (other than this one) whose environment holds TREP_DOMAIN=<domain>.
std::vector<pid_t> processes_on_domain(int domain);
// Processes of one launch: the launcher gives its children TREP_GRAPH=<graph id> (launch-<pid>).
std::vector<pid_t> processes_of_graph(const std::string& graph);
// Processes (other than this one) with `needle` (NAME=value) in their environment.
std::vector<pid_t> processes_with_env(const std::string& needle);

// After a process was killed: clears zombie segments (remove_zombie_segments) and the domain's ports.
void clean_shm_of_domain(int domain);

// Cleans the domain's shared memory when the test ends, whether it passed or failed.
struct DomainShmGuard {
  int domain;
  ~DomainShmGuard() { clean_shm_of_domain(domain); }
};

}  // namespace trep::test_support
