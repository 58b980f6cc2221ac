#include "trep/components/app.hpp"

#include <fastdds/dds/log/Log.hpp>

#include <cstdio>
#include <exception>

#include "trep/components/log.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/security.hpp"

namespace trep {

const std::vector<std::string> kLogLevels = {"trace", "debug", "info", "warn", "error", "critical", "off"};

dds::DdsOptions CommonOptions::dds() const {
  dds::DdsOptions o;
  o.domain_id = domain_id >= 0 ? domain_id : dds::domain_from_env(0);
  o.qos_file = qos_file.empty() ? dds::default_qos_file() : qos_file;
  o.graph = graph.empty() ? dds::graph_from_env() : graph;
  o.security_dir = security_dir.empty() ? dds::security_dir_from_env() : security_dir;
  return o;
}

std::string CommonOptions::model_path() const {
  return model_file.empty() ? source_path("model/trep_r.yaml") : model_file;
}

void add_common_options(CLI::App& app, CommonOptions& options) {
  app.add_option("--domain", options.domain_id, "DDS domain id (default: $TREP_DOMAIN or 0)")
      ->check(integer_in(0, 232));
  app.add_option("--graph", options.graph,
                 "graph id: this process talks only to the graph's other processes (DDS partition trep.<graph>; "
                 "default: $TREP_GRAPH or 'default')")
      ->check([](const std::string& graph) { return dds::graph_id_problem(graph); });
  app.add_option("--qos", options.qos_file, "Fast DDS QoS XML profiles (default: $TREP_QOS_FILE or deploy/qos.xml)")
      ->check(CLI::ExistingFile);
  add_security_option(app, options.security_dir);
  app.add_option("--model", options.model_file, "TREP-R model YAML (default: model/trep_r.yaml)");
  app.add_option("--log-level", options.log_level, "trace, debug, info, warn, error (default: $TREP_LOG_LEVEL or info)")
      ->check(CLI::IsMember(kLogLevels));
}

void add_security_option(CLI::App& app, std::string& dir) {
  app.add_option("--security", dir,
                 "DDS Security on, with the identities and signed documents in DIR (deploy/security/make_security.sh; "
                 "default: $TREP_SECURITY_DIR or off)")
      ->check(CLI::ExistingDirectory);
}

void add_peers_option(CLI::App& app, std::string& list) {
  app.add_option("--peers", list,
                 "the graph's processes whose readers of this process's topics (per the topic catalog) must match before "
                 "its first sample, comma-separated participant names (default: " + (list.empty() ? std::string("none") : list) + ")");
}

int run_main(const std::string& name, const CommonOptions& options, const std::function<int()>& body) {
  try {
    log::init(name, options.log_level);
    const int code = body();
    eprosima::fastdds::dds::Log::Flush();
    return code == 0 && dds::listener_exceptions() > 0 ? 2 : code;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", name.c_str(), e.what());
    eprosima::fastdds::dds::Log::Flush();
    return 2;
  }
}

}  // namespace trep
