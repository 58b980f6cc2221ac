// A sweep's variants from its lists, and the config each variant runs with (no process started).
#include <gtest/gtest.h>

#include <fstream>

#include "trep/components/config.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/deploy/launcher.hpp"
#include "trep/experiment/sweep.hpp"

using trep::experiment::SweepVariant;

namespace {

trep::deploy::LaunchConfig load(const trep::TempDir& dir, const std::string& yaml) {
  std::ofstream(dir.file("friction.yaml")) << "viscous_n_m_s_rad: [0.1, 0.05, 0.01]\n";
  std::ofstream(dir.file("deploy.yaml")) << yaml;
  return trep::deploy::load_launch_config(dir.file("deploy.yaml"), TREP_SOURCE_DIR);
}

}  // namespace

TEST(Sweep, TheProductOfTheListsWithTheFrictionScaleOnlyWhereALawUsesIt) {
  trep::TempDir dir;
  const trep::deploy::LaunchConfig config =
      load(dir, "output_dir: " + dir.file("out") + "\nsweep:\n  law: [pinv, pivs_sr]\n  radius_m: [0.06, 0.07]\n"
                "  friction_scale: [0.5, 2]\n  friction: " + dir.file("friction.yaml") + "\n");
  ASSERT_TRUE(config.sweep);
  EXPECT_TRUE(config.runs.empty());
  const std::vector<SweepVariant> variants = trep::experiment::sweep_variants(*config.sweep);
  // pinv once per radius; pivs_sr per radius and scale.
  ASSERT_EQ(variants.size(), 6u);
  const std::vector<std::tuple<std::string, double, std::optional<double>>> expected = {
      {"pinv", 0.06, std::nullopt}, {"pinv", 0.07, std::nullopt}, {"pivs_sr", 0.06, 0.5},
      {"pivs_sr", 0.06, 2.0},       {"pivs_sr", 0.07, 0.5},       {"pivs_sr", 0.07, 2.0}};
  for (std::size_t k = 0; k < variants.size(); ++k) {
    EXPECT_EQ(variants[k].name, "v" + std::to_string(k));
    EXPECT_EQ(variants[k].law, std::get<0>(expected[k])) << k;
    EXPECT_EQ(variants[k].radius_m, std::get<1>(expected[k])) << k;
    EXPECT_EQ(variants[k].friction_scale, std::get<2>(expected[k])) << k;
  }
}

TEST(Sweep, AVariantRunsAloneInItsOwnGraphAndFolder) {
  trep::TempDir dir;
  trep::deploy::LaunchConfig config =
      load(dir, "output_dir: " + dir.file("out") + "\ntrajectory: {radius_m: 0.065}\nsweep:\n  law: [pivs, pivs_sr]\n"
                "  friction: " + dir.file("friction.yaml") + "\n");
  config.graph = "g";
  const std::vector<SweepVariant> variants = trep::experiment::sweep_variants(*config.sweep);
  ASSERT_EQ(variants.size(), 2u);
  EXPECT_FALSE(variants[0].friction_scale);
  EXPECT_EQ(variants[1].friction_scale, 1.0);  // the friction file as it is

  const trep::deploy::LaunchConfig plain = trep::experiment::variant_config(config, variants[0]);
  EXPECT_EQ(plain.graph, "g-v0");
  EXPECT_EQ(plain.output_dir, dir.file("out") + "/v0");
  EXPECT_EQ(plain.process_log_dir, plain.output_dir);
  EXPECT_FALSE(plain.sweep);
  EXPECT_EQ(plain.radius_m, 0.065);  // the config's circle
  ASSERT_EQ(plain.runs.size(), 1u);
  EXPECT_EQ(plain.runs[0].law, "pivs");
  EXPECT_EQ(plain.runs[0].name, "pivs");
  EXPECT_TRUE(plain.runs[0].friction.empty());

  const trep::deploy::LaunchConfig with_friction = trep::experiment::variant_config(config, variants[1]);
  EXPECT_EQ(with_friction.graph, "g-v1");
  EXPECT_EQ(with_friction.runs[0].friction, dir.file("friction.yaml"));
  EXPECT_EQ(with_friction.runs[0].friction_scale, 1.0);

  config.graph = std::string(62, 'g');  // "-v0" makes 65 characters: one too many
  try {
    trep::experiment::variant_config(config, variants[0]);
    FAIL() << "a 65-character graph id was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("graph: ", 0), 0u) << e.what();
  }
}

TEST(Sweep, AvailableCoresFollowTheAffinity) {
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  EXPECT_EQ(trep::experiment::available_cores(), static_cast<unsigned>(CPU_COUNT(&set)));
}
