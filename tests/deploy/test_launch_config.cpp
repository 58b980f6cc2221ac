// The repo's deploy configs load, and a split graph's discovery keys say what they mean (no
// process started; bad keys are in tests/integration/test_bad_input.cpp).
#include <gtest/gtest.h>

#include <filesystem>

#include "trep/deploy/launcher.hpp"

namespace {

trep::deploy::LaunchConfig load_repo_config(const std::string& name) {
  return trep::deploy::load_launch_config(std::string(TREP_SOURCE_DIR) + "/deploy/" + name, TREP_SOURCE_DIR);
}

}  // namespace

// A config in deploy/ that no longer loads (a key renamed, a file moved) fails here, not at a user's launch.
TEST(DeployConfigs, EveryLaunchConfigOfTheRepoLoads) {
  int loaded = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(TREP_SOURCE_DIR) + "/deploy")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".yaml" || name == "logger.yaml") continue;  // logger.yaml: the logger's own
    EXPECT_NO_THROW(load_repo_config(name)) << name;
    ++loaded;
  }
  EXPECT_GE(loaded, 6);
}

TEST(DeployConfigs, TheTwoComputerConfigsPlaceEveryProcessAndNameHowItIsFound) {
  const trep::deploy::LaunchConfig server = load_repo_config("multihost.yaml");
  EXPECT_EQ(server.discovery_server.host, "control");
  EXPECT_EQ(server.discovery_server.locator(), "10.0.0.1:11811");
  EXPECT_TRUE(server.discovery_peers.empty());
  EXPECT_FALSE(server.security.enabled);

  const trep::deploy::LaunchConfig secure = load_repo_config("multihost_secure.yaml");
  EXPECT_TRUE(secure.discovery_server.host.empty());
  const std::map<std::string, std::string> peers = {{"control", "10.0.0.1"}, {"robot", "10.0.0.2"}};
  EXPECT_EQ(secure.discovery_peers, peers);
  EXPECT_TRUE(secure.security.enabled);
  const std::map<std::string, std::vector<std::string>> hosts = {{"control", {"logger", "trajectory", "controller"}},
                                                                 {"robot", {"plant"}}};
  EXPECT_EQ(secure.hosts, hosts);
}
