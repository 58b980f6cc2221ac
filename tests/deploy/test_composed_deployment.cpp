// A composed deployment without processes: the deploy key, the container's command line from the
// process table, and how the components' ends make the container's exit.
#include <gtest/gtest.h>

#include <fstream>

#include "trep/components/config.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/composed/container.hpp"
#include "trep/deploy/launcher.hpp"
#include "trep/deploy/supervisor.hpp"

using namespace trep;

namespace {

deploy::LaunchConfig load(const TempDir& dir, const std::string& yaml) {
  std::ofstream(dir.file("deploy.yaml")) << yaml;
  return deploy::load_launch_config(dir.file("deploy.yaml"), TREP_SOURCE_DIR);
}

std::string load_error(const TempDir& dir, const std::string& yaml) {
  try {
    load(dir, yaml);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ComposedDeployment, TheDeployKeyChoosesTheContainerAndProcessesStayTheDefault) {
  TempDir dir("test_composed_deployment");
  EXPECT_EQ(load(dir, "runs: [{law: pivs}]\n").deployment, "processes");
  EXPECT_EQ(load(dir, "deployment: composed\nruns: [{law: pivs}]\n").deployment, "composed");
  EXPECT_EQ(load(dir, "deployment: processes\nruns: [{law: pivs}]\n").deployment, "processes");
  EXPECT_EQ(load(dir, "deployment: composed\nsweep: {law: [pivs, pinv]}\n").deployment, "composed") << "a sweep's too";
}

TEST(ComposedDeployment, AnUnknownOrUnfitDeploymentNamesTheKey) {
  TempDir dir("test_composed_deployment");
  const std::string unknown = load_error(dir, "deployment: threads\nruns: [{law: pivs}]\n");
  EXPECT_NE(unknown.find("deployment"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("composed"), std::string::npos) << "the known choices: " << unknown;
  const std::string hardware = load_error(dir, "deployment: composed\nplant: hw\nruns: [{law: pivs_velocity}]\n");
  EXPECT_NE(hardware.find("deployment"), std::string::npos) << hardware;
  EXPECT_NE(hardware.find("plant: sim"), std::string::npos) << hardware;
  deploy::LaunchConfig config;
  config.plant = "hw";
  EXPECT_THROW(deploy::check_deployment("composed", config), std::invalid_argument);
  EXPECT_NO_THROW(deploy::check_deployment("processes", config));
  EXPECT_THROW(deploy::check_deployment("", config), std::invalid_argument);
}

TEST(ComposedDeployment, EachComponentGetsItsProcesssFlagsAfterItsSubcommand) {
  const std::vector<std::string> argv = deploy::composed_argv(
      "/b/deploy/composed/trep_composed",
      {{"trajectory", {"/b/trajectory/trep_trajectory", "--domain", "3", "--radius", "0.07"}},
       {"controller", {"/b/controller/trep_controller", "--domain", "3", "--law", "pinv"}},
       {"plant_sim", {"/b/plant_sim/trep_plant_sim", "--clock", "lockstep"}}});
  const std::vector<std::string> expected = {"/b/deploy/composed/trep_composed", "trajectory", "--domain", "3", "--radius",
                                             "0.07", "controller", "--domain", "3", "--law", "pinv", "plant_sim", "--clock",
                                             "lockstep"};
  EXPECT_EQ(argv, expected);
}

TEST(ComposedDeployment, TheFirstFailingComponentDecidesTheExitAndIsNamed) {
  using composed::ComponentEnd;
  // The plant ended the run, then the others stopped when asked: a clean run.
  EXPECT_EQ(composed::container_outcome({{"plant_sim", 0, "", true}, {"controller", 0, "", false}, {"logger", 0, "", false}}).code, 0);
  // Ctrl-C: everyone stopped when asked.
  EXPECT_EQ(composed::container_outcome({{"controller", 0, "", false}, {"plant_sim", 0, "", false}}).code, 0);
  // A start-up error in the trajectory: exit 2 naming it, whatever ended after it.
  const composed::Outcome bad_plan =
      composed::container_outcome({{"trajectory", 2, "plan.yaml: segments: expected a list", true}, {"plant_sim", 0, "", false}});
  EXPECT_EQ(bad_plan.code, 2);
  EXPECT_EQ(bad_plan.message, "trajectory: error: plan.yaml: segments: expected a list");
  // The plant's safe stop keeps its exit code 3.
  const composed::Outcome safe_stop = composed::container_outcome({{"plant_sim", 3, "", true}, {"controller", 0, "", false}});
  EXPECT_EQ(safe_stop.code, 3);
  EXPECT_NE(safe_stop.message.find("plant_sim"), std::string::npos) << safe_stop.message;
  // A controller that stopped on its own (a rejected plan) with exit 2.
  EXPECT_EQ(composed::container_outcome({{"controller", 2, "", true}, {"plant_sim", 0, "", false}}).message,
            "component 'controller' failed (exit 2)");
  // A component other than the plant that ended before the run did, even with exit 0, is a failure.
  const composed::Outcome early = composed::container_outcome({{"trajectory", 0, "", true}, {"plant_sim", 0, "", false}});
  EXPECT_EQ(early.code, 1);
  EXPECT_NE(early.message.find("trajectory"), std::string::npos) << early.message;
}
