#pragma once
// What every process's main shares: common flags and one-line errors with a non-zero exit.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "trep/components/command_line.hpp"
#include "trep/components/dds.hpp"

namespace trep {

struct CommonOptions {
  int domain_id = -1;          // -1: TREP_DOMAIN or 0
  std::string qos_file;        // empty: TREP_QOS_FILE or deploy/qos.xml
  std::string model_file;      // empty: model/trep_r.yaml
  std::string log_level;       // empty: TREP_LOG_LEVEL or info
  std::string graph;           // empty: TREP_GRAPH or "default"
  std::string security_dir;    // empty: TREP_SECURITY_DIR or none (DDS Security off)

  dds::DdsOptions dds() const;
  std::string model_path() const;
};

void add_common_options(CLI::App& app, CommonOptions& options);
// --security DIR (in the common options; alone for the tools with options of their own).
void add_security_option(CLI::App& app, std::string& dir);

// --peers NAME,...: the graph's other processes (participant names, e.g. trep_logger) whose readers
// of this process's topics, as the topic catalog lists them, must match before its first sample.
// The supervisor passes its process table; `list` holds the default. Parse with dds::parse_peers.
void add_peers_option(CLI::App& app, std::string& list);

// Names spdlog accepts for --log-level.
extern const std::vector<std::string> kLogLevels;

// Runs `body` with logging set up; any exception becomes "<name>: error: <what>" on stderr and
// exit code 2 (configuration and start-up failures), so no program ends in a crash or a trace.
int run_main(const std::string& name, const CommonOptions& options, const std::function<int()>& body);

}  // namespace trep
