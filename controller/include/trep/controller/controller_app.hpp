#pragma once
// trep_controller's flags and body, shared by its own main and by a composed deployment's
// container (deploy/composed), so that the component gets exactly the options the process does.
#include <CLI/CLI.hpp>

#include <string>

#include "trep/components/app.hpp"

namespace trep::controller {

struct ControllerFlags {
  std::string law = "pivs";
  std::string friction_file;
  int command_readers = 1, diagnostics_readers = 0, estimate_readers = 0;
  double start_timeout_s = 30;
  std::string peers;
  int rt_priority = 0;
  std::string loop_transport = "reliable";
};

// --law, --friction, --peers, --command-readers, --diagnostics-readers, --estimate-readers,
// --rt-priority, --start-timeout, --loop-transport.
void add_controller_flags(CLI::App& app, ControllerFlags& flags);
// After parsing: loads the model (and friction model), then serves until shutdown; throws on start-up errors.
int run_controller(const CommonOptions& common, const ControllerFlags& flags);

}  // namespace trep::controller
