#pragma once
// The supervisor: runs the graph of one run from a declarative process table. It starts the
// graph's processes, waits until every one reports READY on trep/lifecycle, starts the plant,
// watches them all (one that dies stops the graph, named with its last status), stops them in
// parallel with a bounded grace and cleans what killed ones left in /dev/shm. It reads the
// controller's diagnostics itself, so a run has its samples even without the logger.
#include <trep.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "trep/components/process.hpp"
#include "trep/deploy/launcher.hpp"
#include "trep/model/model.hpp"

namespace trep::deploy {

// Ctrl-C (SIGINT/SIGTERM) during a run: the graph was stopped.
class RunInterrupted : public std::runtime_error {
 public:
  RunInterrupted() : std::runtime_error("interrupted") {}
};

struct GraphRun {
  std::vector<ControllerDiagnostics> diagnostics;  // the plan's periods (plan time >= 0), in seq order
  double motion_end_s = 0;                         // the plan's final hold starts here
  std::string log_file;                            // the run's MCAP log; empty without the logger
};

// Makes or refreshes the security material of `security.dir` (make_security.sh under `root`);
// throws RunInterrupted on Ctrl-C, std::runtime_error with the script's exit if it fails. Nothing when security is off.
void prepare_security(const SecurityConfig& security, const std::string& root);

// A split graph's discovery. With config.discovery_server this process and its children become the
// server's clients, and the launcher of the server's host starts it (stopped with the pointer);
// with config.discovery_peers they announce themselves to every host's address (no server: null).
std::unique_ptr<ChildProcess> start_split_discovery(const LaunchConfig& config);

// A composed deployment (`deployment: composed`): the container under the build tree, which runs
// the logger, trajectory, controller and simulated plant as components of one process.
inline constexpr const char* kContainerExecutable = "deploy/composed/trep_composed";
struct ComposedComponent {
  std::string subcommand;                 // the container's subcommand (logger, trajectory, controller, plant_sim)
  std::vector<std::string> process_argv;  // the command line its process would get (the executable first)
};
// The container's command line: each component's subcommand followed by its process's flags.
std::vector<std::string> composed_argv(const std::string& container, const std::vector<ComposedComponent>& components);

// One run of the graph; throws RunInterrupted, or std::runtime_error naming the process or the
// wait that failed.
GraphRun run_graph(const LaunchConfig& config, const model::TrepModel& model, const RunSpec& run,
                   const std::string& friction_file);

}  // namespace trep::deploy
