// trep_live_view: the running graph in Foxglove, live (see live_view.hpp).
#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/live_view/live_view.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R live view: a Foxglove WebSocket server (foxglove.websocket.v1) forwarding every trep topic of the graph"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::live_view::ServerOptions options;
  app.add_option("--address", options.address, "address to listen on (default 127.0.0.1: this machine only)")
      ->check(CLI::Validator([](std::string& value) { return trep::ip_address_problem(value); }, "ADDRESS"));
  app.add_option("--port", options.port, "TCP port to listen on (1..65535, default 8765)")->check(trep::integer_in(1, 65535));
  long queue = static_cast<long>(options.queue_messages);
  app.add_option("--queue", queue, "per client: messages waiting for its socket before the oldest is dropped (16..1000000, default 1024)")
      ->check(trep::integer_in(16, 1000000));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_live_view")) return *code;
  options.queue_messages = static_cast<std::size_t>(queue);
  return trep::run_main("trep_live_view", common, [&] { return trep::live_view::run_live_view(options, common.dds()); });
}
