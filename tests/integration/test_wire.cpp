// Wire-level inspection: tshark (Debian's Wireshark CLI) captures a graph that runs over UDP on
// loopback (deploy/qos_udp.xml, no shared memory) and decodes its RTPS DATA submessages by topic.
#include <gtest/gtest.h>

#include <map>
#include <sstream>

#include "../support/capture.hpp"
#include "../support/programs.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainWire = 95;

// RTPS DATA submessages per topic name in a capture (a packet may carry several topics).
std::map<std::string, int> data_per_topic(const std::string& capture) {
  std::map<std::string, int> count;
  for (const std::string& line : tshark_fields(capture, "rtps.sm.id == 0x15", {"rtps.param.topicName"})) {
    std::istringstream topics(line);
    for (std::string topic; std::getline(topics, topic, ',');)
      if (!topic.empty()) ++count[topic];
  }
  return count;
}

}  // namespace

TEST(Wire, TsharkSeesTheGraphsDataSubmessagesByTopic) {
  TempDir dir;
  LoopbackCapture capturing(dir, kDomainWire);
  const ScenarioRun run = run_scenario(kDomainWire, {"--law", "pivs", "--no-plots", "--qos", source("deploy/qos_udp.xml")});
  const std::string capture = capturing.stop();
  ASSERT_EQ(run.result.status, 0) << run.result.err;

  const std::map<std::string, int> data = data_per_topic(capture);
  // 4000 periods: each state goes to the controller and the logger, each command to the plant and
  // the logger, each diagnostics sample to the launcher and the logger.
  for (const char* topic : {"trep/plant/state", "trep/controller/command", "trep/controller/diagnostics"}) {
    const auto it = data.find(topic);
    ASSERT_NE(it, data.end()) << topic;
    EXPECT_GE(it->second, 2 * 4000) << topic;
  }
  EXPECT_GE(data.count("trep/trajectory") ? data.at("trep/trajectory") : 0, 1);
}
