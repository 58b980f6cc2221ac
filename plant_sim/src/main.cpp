// trep_plant_sim: the Simbody stand-in for TREP-R behind the plant seam (components/plant).
#include "trep/components/shutdown.hpp"
#include "trep/plant_sim/plant_sim_app.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R simulated plant (Simbody): publishes trep/plant/state, applies trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::plant_sim::PlantSimFlags flags;
  trep::plant_sim::add_plant_sim_flags(app, flags);
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_plant_sim")) return *code;
  return trep::run_main("trep_plant_sim", common, [&] { return trep::plant_sim::run_plant_sim(common, flags, app); });
}
