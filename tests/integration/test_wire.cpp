// Wire-level inspection: tshark (Debian's Wireshark CLI) captures a graph that runs over UDP on
// loopback (deploy/qos_udp.xml, no shared memory) and decodes its RTPS DATA submessages by topic.
#include <gtest/gtest.h>

#include <signal.h>

#include <map>
#include <sstream>
#include <thread>

#include "../support/programs.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainWire = 95;

// RTPS DATA submessages per topic name in a capture (a packet may carry several topics).
std::map<std::string, int> data_per_topic(const std::string& capture) {
  const ProgramResult r = run_program({"/usr/bin/tshark", "-r", capture, "-Y", "rtps.sm.id == 0x15", "-T", "fields",
                                       "-e", "rtps.param.topicName"},
                                      {}, std::chrono::seconds(120));
  EXPECT_EQ(r.status, 0) << r.err;
  std::map<std::string, int> count;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream topics(line);
    for (std::string topic; std::getline(topics, topic, ',');)
      if (!topic.empty()) ++count[topic];
  }
  return count;
}

}  // namespace

TEST(Wire, TsharkSeesTheGraphsDataSubmessagesByTopic) {
  TempDir dir;
  const std::string capture = dir.file("graph.pcapng");
  const int first_port = 7400 + 250 * kDomainWire;
  trep::ChildProcess tshark("tshark",
                      {"/usr/bin/tshark", "-i", "lo", "-f",
                       "udp portrange " + std::to_string(first_port) + "-" + std::to_string(first_port + 249), "-w",
                       capture, "-q"},
                      {}, dir.file("tshark.out"), dir.file("tshark.err"));
  bool capturing = false;
  for (int i = 0; i < 400 && !capturing; ++i) {
    capturing = read_file(dir.file("tshark.err")).find("Capturing on") != std::string::npos;
    if (!capturing) std::this_thread::sleep_for(25ms);
  }
  ASSERT_TRUE(capturing) << read_file(dir.file("tshark.err"));
  const ScenarioRun run = run_scenario(kDomainWire, {"--law", "pivs", "--no-plots", "--qos", source("deploy/qos_udp.xml")});
  tshark.send_signal(SIGINT);
  ASSERT_TRUE(tshark.wait_for(20s).has_value());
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
