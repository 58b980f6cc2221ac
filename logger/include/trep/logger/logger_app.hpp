#pragma once
// trep_logger's flags and body, shared by its own main and by a composed deployment's container
// (deploy/composed), so that the component gets exactly the options the process does.
#include <CLI/CLI.hpp>

#include <string>

#include "trep/components/app.hpp"
#include "trep/logger/recorder.hpp"

namespace trep::logger {

struct LoggerFlags {
  std::string out;  // empty: trep_<date>_<time>.mcap
  std::string config_file, compression, clock = "wall";
  double chunk_ms = 0;
  long chunk_bytes = 0;
  bool best_effort = false;
};

// --out, --config, --compression, --chunk-ms, --chunk-bytes, --clock, --best-effort.
void add_logger_flags(CLI::App& app, LoggerFlags& flags);
// The recorder's options from the parsed flags (the config file read and checked).
RecorderOptions recorder_options(const LoggerFlags& flags);

}  // namespace trep::logger
