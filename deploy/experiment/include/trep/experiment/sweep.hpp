#pragma once
// Many runs at once: the variants of a sweep (the deploy config's `sweep:`, every combination of its
// lists), each one run through a graph of its own (graph id <graph>-v<k>, so the DDS partition
// trep.<graph>-v<k>), up to `jobs` at a time, job j on domain domain_id + j. They run lockstep, so
// each variant's metrics are bit-identical to those of the same run alone.
#include <optional>
#include <string>
#include <vector>

#include "trep/deploy/launcher.hpp"

namespace trep::experiment {

struct SweepVariant {
  std::string name;                      // v<k>: its graph id's suffix and its output sub-folder
  std::string law;
  std::optional<double> radius_m;        // the swept radius; none: the config's circle
  std::optional<double> friction_scale;  // set for the laws that feed forward sweep.friction
};

// The variants in order: law outermost, then radius, then friction scale. The friction scale varies
// only the laws that use the friction model; the others run once per radius.
std::vector<SweepVariant> sweep_variants(const deploy::SweepSpec& sweep);

// The config of one variant: `config` with its graph id, its output sub-folder (the processes'
// output as <process>.log there too), its radius and its one run. Throws std::invalid_argument
// (naming `graph`) when the variant's graph id is not a valid one.
deploy::LaunchConfig variant_config(const deploy::LaunchConfig& config, const SweepVariant& variant);

// The cores this process may run on (its CPU affinity), at least 1: the default of --jobs.
unsigned available_cores();

// Runs every variant of config.sweep, `jobs` at a time (one at a time on the hardware path; throws
// std::invalid_argument naming --jobs if the jobs' domains would pass 232), each through a launcher
// process of its own: `launcher_argv` (this launch's command line) with --sweep-variant K
// --sweep-domain D, its output in the variant's launcher.log. One progress line, then a summary
// table; writes sweep.json and metrics.json (by variant) to config.output_dir, each variant's log
// and metrics.json to its sub-folder. A failing variant does not stop the others. Returns 0, 1 if
// a variant failed, 130 on Ctrl-C (every variant's launcher stopped, and so its graph).
int run_sweep(const deploy::LaunchConfig& config, unsigned jobs, const std::vector<std::string>& launcher_argv);

// One variant of config.sweep (the k-th of sweep_variants) as a plain run on `domain_id`: what a
// variant's launcher runs. Throws std::invalid_argument if there is no such variant.
int run_sweep_variant(const deploy::LaunchConfig& config, std::size_t k, int domain_id);

}  // namespace trep::experiment
