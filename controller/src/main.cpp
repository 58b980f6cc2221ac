// trep_controller: the control-law process (see controller_node.hpp).
#include "trep/components/shutdown.hpp"
#include "trep/controller/controller_app.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R controller: answers every trep/plant/state with a trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::controller::ControllerFlags flags;
  trep::controller::add_controller_flags(app, flags);
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_controller")) return *code;
  return trep::run_main("trep_controller", common, [&] { return trep::controller::run_controller(common, flags); });
}
