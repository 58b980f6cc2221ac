// trep_controller: the control-law process (see controller_node.hpp).
#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/controller/controller_node.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R controller: answers every trep/plant/state with a trep/controller/command"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  std::string law = "pivs";
  app.add_option("--law", law, "control law: pivs (b_b from the model) or pinv (b_b = 0)");
  CLI11_PARSE(app, argc, argv);
  return trep::run_main("trep_controller", common, [&] {
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    trep::controller::ControllerNodeOptions options;
    options.law = trep::controller::parse_law(law);
    options.gains = {model.gains.K_v, model.gains.K_p, trep::controller::law_b_b(options.law, model.gains)};
    trep::controller::ControllerNode node(model.params, options, common.dds());
    return node.run();
  });
}
