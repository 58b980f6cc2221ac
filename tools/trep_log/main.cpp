// trep-log: inspect, export, measure, plot, recover and replay MCAP files written by trep_logger.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "trep/components/app.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/logger/export.hpp"
#include "play.hpp"

namespace {

using namespace trep;

std::string format_time(std::uint64_t ns) { return fmt::format("{:.6f} s", static_cast<double>(ns) * 1e-9); }

// Reading through a damaged tail would silently drop data: say so and stop.
void require_complete(const std::string& path, const mcap::FileInfo& fi) {
  if (!fi.complete)
    throw std::runtime_error(fmt::format("{}: truncated or damaged (readable up to byte {}); `trep-log recover {}` "
                                         "rewrites what is readable as a complete file",
                                         path, fi.valid_bytes, path));
}

int info(const std::string& path) {
  const mcap::FileInfo fi = mcap::read_file(path);
  std::printf("file:        %s\n", path.c_str());
  std::string holds;
  if (!fi.has_summary) {
    holds = "no summary section: not indexed";
  } else {
    std::vector<std::string> parts = {"summary"};
    if (fi.has_statistics) parts.push_back("statistics");
    parts.push_back(fi.has_chunk_index ? "chunk index" : "no chunk index");
    holds = fmt::format("{}", fmt::join(parts, ", "));
  }
  std::printf("complete:    %s\n", fi.complete ? fmt::format("yes (footer and CRCs intact; {})", holds).c_str()
                                              : "NO (truncated or damaged: run `trep-log recover`)");
  std::printf("compression: %s\n", fi.compression.empty() ? "none" : fi.compression.c_str());
  std::printf("chunks:      %llu\n", static_cast<unsigned long long>(fi.chunks));
  std::printf("messages:    %llu\n", static_cast<unsigned long long>(fi.messages));
  if (fi.messages > 0)
    std::printf("time span:   %s (log time %s .. %s)\n", format_time(fi.end_time_ns - fi.start_time_ns).c_str(),
                format_time(fi.start_time_ns).c_str(), format_time(fi.end_time_ns).c_str());
  for (const auto& [name, entries] : fi.metadata) {
    std::vector<std::string> pairs;
    for (const auto& [key, value] : entries) pairs.push_back(key + "=" + value);
    std::printf("metadata:    %s: %s\n", name.c_str(), fmt::format("{}", fmt::join(pairs, ", ")).c_str());
  }
  std::printf("%-32s %-30s %10s\n", "topic", "type", "messages");
  for (const mcap::Channel& c : fi.channels) {
    std::string type;
    for (const mcap::Schema& s : fi.schemas)
      if (s.id == c.schema_id) type = s.name;
    const auto n = fi.message_count.count(c.id) ? fi.message_count.at(c.id) : 0;
    std::printf("%-32s %-30s %10llu\n", c.topic.c_str(), type.c_str(), static_cast<unsigned long long>(n));
  }
  std::fflush(stdout);
  require_complete(path, fi);
  return 0;
}

int metrics(const std::vector<std::string>& files, const std::string& out) {
  std::vector<std::pair<std::string, experiment::RunMetrics>> runs;
  for (const std::string& f : files) {
    const experiment::RunLog run = experiment::load_run(f);
    require_complete(f, run.info);
    runs.emplace_back(run.law, experiment::metrics_of(run));
  }
  const std::string json = experiment::metrics_json(runs);
  if (out.empty()) {
    std::fputs(json.c_str(), stdout);
  } else {
    std::ofstream(out) << json;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Shutdown::install();
  CLI::App app{"trep-log: inspect, export, measure, plot, recover and replay TREP-R MCAP logs"};
  app.require_subcommand(1);

  std::string file, topic, out, model_file = source_path("model/trep_r.yaml");
  std::vector<std::string> files;
  auto* info_cmd = app.add_subcommand("info", "topics, types, message counts, time span, compression, completeness");
  info_cmd->add_option("FILE", file, "MCAP file")->required();

  auto* export_cmd = app.add_subcommand("export", "CSV of one topic, a column per field (arrays as q[0], q[1], ...)");
  export_cmd->add_option("FILE", file, "MCAP file")->required();
  export_cmd->add_option("--topic", topic, "topic to export, e.g. trep/plant/state")->required();
  export_cmd->add_option("--out", out, "CSV file (default: standard output)");

  auto* metrics_cmd = app.add_subcommand("metrics", "the per-law metrics of metrics.json, from the log alone");
  metrics_cmd->add_option("FILES", files, "MCAP files (one run each)")->required();
  metrics_cmd->add_option("--out", out, "JSON file (default: standard output)");

  auto* plot_cmd = app.add_subcommand("plot", "the six Fig. 6 panels as PNG, the runs overlaid");
  plot_cmd->add_option("FILES", files, "MCAP files (one run each)")->required();
  plot_cmd->add_option("--out", out, "folder for the PNG files (default: the first file's folder)");
  plot_cmd->add_option("--model", model_file, "model YAML for the centre-of-mass path (default: model/trep_r.yaml)");

  auto* friction_cmd = app.add_subcommand("friction", "identify the joint viscous friction from a logged run");
  friction_cmd->add_option("FILE", file, "MCAP file of a run")->required();
  friction_cmd->add_option("--out", out, "friction model YAML for trep_controller --friction (default: standard output)");
  friction_cmd->add_option("--model", model_file, "model YAML (its inertia; default: model/trep_r.yaml)");

  auto* recover_cmd = app.add_subcommand("recover", "rewrite a truncated log (e.g. NAME.mcap.active) as a complete file");
  recover_cmd->add_option("FILE", file, "truncated MCAP file")->required();
  recover_cmd->add_option("--out", out, "output (default: FILE without .active, or FILE.recovered.mcap)");

  log_tool::PlayOptions play;
  int play_domain = -1;
  std::string play_qos;
  auto* play_cmd = app.add_subcommand("play", "publish a log again with its original timing (graph 'replay' by default)");
  play_cmd->add_option("FILE", play.file, "MCAP file")->required();
  play_cmd->add_option("--rate", play.rate, "playback speed (default 1: as recorded; 2: twice as fast)")
      ->check(trep::positive_up_to(1000));
  play_cmd->add_option("--topics", play.topics, "only these topics, comma-separated (default: all)")->delimiter(',');
  play_cmd->add_option("--domain", play_domain, "DDS domain id (default: $TREP_DOMAIN or 0)")->check(trep::integer_in(0, 232));
  play_cmd->add_option("--graph", play.dds.graph,
                       std::string("graph id whose partition receives the samples (default: ") + log_tool::kReplayGraph + ")")
      ->check([](const std::string& g) { return trep::dds::graph_id_problem(g); });
  play_cmd->add_option("--qos", play_qos, "Fast DDS QoS profiles (default: $TREP_QOS_FILE or deploy/qos.xml)")->check(CLI::ExistingFile);
  play_cmd->add_option("--wait", play.wait_for_readers_s, "seconds to wait for a reader of every topic before the first sample (default 2)")
      ->check(trep::positive_up_to(600, "s"));
  play_cmd->add_flag("--force", play.force, "replay trep/plant/state and trep/controller/command into a graph other than 'replay' too");
  play.dds.graph = log_tool::kReplayGraph;

  if (const auto code = trep::parse_command_line(app, argc, argv, "trep-log")) return *code;
  try {
    if (*info_cmd) return info(file);
    if (*play_cmd) {
      play.dds.domain_id = play_domain >= 0 ? play_domain : trep::dds::domain_from_env(0);
      play.dds.qos_file = play_qos.empty() ? trep::dds::default_qos_file() : play_qos;
      return log_tool::play(play);
    }
    if (*export_cmd) {
      require_complete(file, mcap::read_file(file));
      if (out.empty()) {
        logger::export_csv(file, topic, std::cout);
      } else {
        std::ofstream csv(out);
        if (!csv) throw std::runtime_error("cannot write " + out);
        logger::export_csv(file, topic, csv);
      }
      return 0;
    }
    if (*metrics_cmd) return metrics(files, out);
    if (*plot_cmd) {
      std::vector<experiment::RunLog> runs;
      for (const std::string& f : files) {
        runs.push_back(experiment::load_run(f));
        require_complete(f, runs.back().info);
      }
      const std::string dir = !out.empty() ? out : std::filesystem::path(files.front()).parent_path().string();
      const model::TrepModel model = model::load_model(model_file);
      for (const std::string& png : experiment::plot_runs(runs, model.params, dir.empty() ? "." : dir))
        std::printf("%s\n", png.c_str());
      return 0;
    }
    if (*friction_cmd) {
      const experiment::RunLog run = experiment::load_run(file);
      require_complete(file, run.info);
      const experiment::FrictionFit fit = experiment::identify_friction(run, model::load_model(model_file).params);
      const std::string text = experiment::friction_yaml(fit, file);
      if (out.empty()) {
        std::fputs(text.c_str(), stdout);
      } else {
        std::ofstream(out) << text;
      }
      return 0;
    }
    if (*recover_cmd) {
      if (out.empty()) {
        const std::string suffix = ".active";
        out = file.size() > suffix.size() && file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0
                  ? file.substr(0, file.size() - suffix.size())
                  : file + ".recovered.mcap";
      }
      const mcap::RecoverReport r = mcap::recover(file, out);
      std::printf("recovered %llu messages from %llu whole chunks into %s (%llu chunks; %llu bytes of the input dropped)\n",
                  static_cast<unsigned long long>(r.messages), static_cast<unsigned long long>(r.chunks), out.c_str(),
                  static_cast<unsigned long long>(r.output_chunks), static_cast<unsigned long long>(r.dropped_bytes));
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trep-log: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
