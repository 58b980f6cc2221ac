// trep_logger: records every topic of the graph to one MCAP file (see recorder.hpp).
#include "trep/components/shutdown.hpp"
#include "trep/logger/logger_app.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R logger: records every trep topic to an MCAP file (zstd chunks, crash-safe)"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::logger::LoggerFlags flags;
  trep::logger::add_logger_flags(app, flags);
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_logger")) return *code;
  return trep::run_main("trep_logger", common,
                        [&] { return trep::logger::run_recorder(trep::logger::recorder_options(flags), common.dds()); });
}
