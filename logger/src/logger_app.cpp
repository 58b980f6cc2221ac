#include "trep/logger/logger_app.hpp"

#include <ctime>

namespace trep::logger {
namespace {
std::string default_file_name() {
  const std::time_t now = std::time(nullptr);
  char text[64];
  std::strftime(text, sizeof text, "trep_%Y%m%d_%H%M%S.mcap", std::localtime(&now));
  return text;
}
}  // namespace

void add_logger_flags(CLI::App& app, LoggerFlags& flags) {
  app.add_option("--out", flags.out, "MCAP file to write (default trep_<date>_<time>.mcap); NAME.mcap.active until closed");
  app.add_option("--config", flags.config_file, "logger YAML: compression, chunk bounds, extra topics")->check(CLI::ExistingFile);
  app.add_option("--compression", flags.compression, "zstd (default), lz4 or none (overrides the config)")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--chunk-ms", flags.chunk_ms, "close a chunk after this much data time [ms] (default 100)")
      ->check(positive_up_to(60000, "ms"));
  app.add_option("--chunk-bytes", flags.chunk_bytes, "close a chunk at this uncompressed size (default 1 MiB)")
      ->check(integer_in(1024L, 1L << 30));
  app.add_option("--clock", flags.clock, "log time: wall (receive time, default) or sim (the samples' plant time: a simulated lockstep run)")
      ->check(CLI::IsMember({"wall", "sim"}));
  app.add_flag("--best-effort", flags.best_effort,
               "read the stream topics best-effort: a stalled logger does not hold the writers, but may miss samples (counted; overrides the config)");
}

RecorderOptions recorder_options(const LoggerFlags& flags) {
  RecorderOptions options;
  options.output_file = flags.out.empty() ? default_file_name() : flags.out;
  options.topics = default_topics();
  if (!flags.config_file.empty()) load_recorder_config(flags.config_file, options);
  if (!flags.compression.empty()) options.writer.compression = mcap::parse_compression(flags.compression);
  if (flags.chunk_ms > 0) options.writer.chunk_duration_ns = static_cast<std::uint64_t>(flags.chunk_ms * 1e6);
  if (flags.best_effort) options.best_effort = true;
  options.sim_clock = flags.clock == "sim";
  if (flags.chunk_bytes > 0) options.writer.chunk_size_bytes = static_cast<std::size_t>(flags.chunk_bytes);
  return options;
}

}  // namespace trep::logger
