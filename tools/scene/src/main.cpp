// trep_scene: the robot as a Foxglove 3D scene on trep/viz/scene (see scene_node.hpp).
#include "trep/components/app.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/scene/scene_node.hpp"

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"TREP-R scene: the robot (cart, links, tip path, reference) as foxglove::SceneUpdate on trep/viz/scene"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  trep::scene::SceneOptions options;
  long every = static_cast<long>(options.every), path_points = static_cast<long>(options.path_points);
  app.add_option("--every", every, "one update per this many plant states (1..100000, default 20: 50 Hz at 1 kHz)")
      ->check(trep::integer_in(1, 100000));
  app.add_option("--path-points", path_points, "the tip path: the last this many drawn tips (2..100000, default 250)")
      ->check(trep::integer_in(2, 100000));
  app.add_option("--reference-points", options.reference_points, "points of the plan's reference line (2..10000, default 100)")
      ->check(trep::integer_in(2, 10000));
  std::string peers;
  trep::add_peers_option(app, peers);
  app.add_option("--start-timeout", options.start_timeout_s, "seconds to wait for the peers' readers (default 30)")
      ->check(trep::positive_up_to(trep::kMaxStartTimeoutS, "s"));
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_scene")) return *code;
  options.every = static_cast<std::uint64_t>(every);
  options.path_points = static_cast<std::size_t>(path_points);
  return trep::run_main("trep_scene", common, [&] {
    if (!peers.empty()) options.peers = trep::dds::parse_peers(peers, "--peers");
    const trep::model::TrepModel model = trep::model::load_model(common.model_path());
    return trep::scene::run_scene(model.params, options, common.dds());
  });
}
