// trep_logger: records every topic of the graph to one MCAP file (see recorder.hpp).
#include <ctime>

#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/logger/recorder.hpp"

namespace {
std::string default_file_name() {
  const std::time_t now = std::time(nullptr);
  char text[64];
  std::strftime(text, sizeof text, "trep_%Y%m%d_%H%M%S.mcap", std::localtime(&now));
  return text;
}
}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R logger: records every trep topic to an MCAP file (zstd chunks, crash-safe)"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  std::string out = default_file_name(), config_file, compression;
  double chunk_ms = 0;
  long chunk_bytes = 0;
  app.add_option("--out", out, "MCAP file to write (default trep_<date>_<time>.mcap); NAME.mcap.active until closed");
  app.add_option("--config", config_file, "logger YAML: compression, chunk bounds, extra topics")->check(CLI::ExistingFile);
  app.add_option("--compression", compression, "zstd (default), lz4 or none (overrides the config)")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--chunk-ms", chunk_ms, "close a chunk after this much data time [ms] (default 100)")
      ->check(trep::positive_up_to(60000, "ms"));
  app.add_option("--chunk-bytes", chunk_bytes, "close a chunk at this uncompressed size (default 1 MiB)")
      ->check(trep::integer_in(1024L, 1L << 30));
  std::string clock = "wall";
  app.add_option("--clock", clock, "log time: wall (receive time, default) or sim (the samples' plant time: a simulated lockstep run)")
      ->check(CLI::IsMember({"wall", "sim"}));
  bool best_effort = false;
  app.add_flag("--best-effort", best_effort,
               "read the stream topics best-effort: a stalled logger does not hold the writers, but may miss samples (counted; overrides the config)");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_logger")) return *code;
  return trep::run_main("trep_logger", common, [&] {
    trep::logger::RecorderOptions options;
    options.output_file = out;
    options.topics = trep::logger::default_topics();
    if (!config_file.empty()) trep::logger::load_recorder_config(config_file, options);
    if (!compression.empty()) options.writer.compression = trep::mcap::parse_compression(compression);
    if (chunk_ms > 0) options.writer.chunk_duration_ns = static_cast<std::uint64_t>(chunk_ms * 1e6);
    if (best_effort) options.best_effort = true;
    options.sim_clock = clock == "sim";
    if (chunk_bytes > 0) options.writer.chunk_size_bytes = static_cast<std::size_t>(chunk_bytes);
    return trep::logger::run_recorder(options, common.dds());
  });
}
