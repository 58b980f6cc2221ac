// Supervision around the happy path, with the real launcher and processes: after a kill -9 of any
// process the rest of the graph stops promptly without a SIGKILL and no shared memory is left
// behind, and a writer that is not the graph's controller cannot command its plant.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <set>
#include <thread>

#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/shm_files.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

// One domain per test so parallel tests never cross-talk.
constexpr int kDomainKill = 100;
constexpr int kDomainIntruder = 101;

// Fast DDS's files in /dev/shm.
std::set<std::string> fast_dds_shm_files() {
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("fastrtps_", 0) == 0 || name.rfind("sem.fastrtps_", 0) == 0) names.insert(name);
  }
  return names;
}

// What appeared since `baseline` and is a leak: files of `domain`'s ports, and segments whose
// owner is dead (a live process's segment, e.g. another program's on this machine, is none).
std::set<std::string> leaked_since(const std::set<std::string>& baseline, int domain) {
  std::set<std::string> leaked;
  for (const std::string& name : fast_dds_shm_files()) {
    if (baseline.count(name)) continue;
    const auto port_at = name.find("fastrtps_port");
    if (port_at != std::string::npos) {
      const int port = std::atoi(name.c_str() + port_at + 13);
      if (port >= 7400 + 250 * domain && port < 7650 + 250 * domain) leaked.insert(name);
      continue;
    }
    const std::string segment = name.size() > 3 && name.compare(name.size() - 3, 3, "_el") == 0
                                    ? name.substr(0, name.size() - 3) : name;
    if (trep::lock_is_free("/dev/shm/" + segment + "_el")) leaked.insert(name);  // its owner is dead
  }
  return leaked;
}

std::uint64_t foreign_commands(const std::string& err) {
  std::smatch m;
  if (!std::regex_search(err, m, std::regex(R"(trep_plant_sim\] info: completed .*foreign (\d+);)")))
    throw std::runtime_error("no plant summary in:\n" + err);
  return std::stoull(m[1]);
}

}  // namespace

TEST(Supervision, AfterAKillNineTheGraphStopsWithinTwoSecondsAndLeavesNoSharedMemory) {
  const DomainShmGuard shm_guard{kDomainKill};  // cleans up if an expectation fails
  const std::set<std::string> baseline = fast_dds_shm_files();
  const std::vector<std::pair<std::string, std::string>> victims = {
      {"trep_logger", "logger"}, {"trep_trajectory", "trajectory"}, {"trep_controller", "controller"},
      {"trep_plant_sim", "plant_sim"}};
  for (const auto& [executable, name] : victims) {
    SCOPED_TRACE(executable);
    BackgroundLaunch run(kDomainKill, {"--clock", "realtime", "--law", "pivs", "--no-plots"});
    // This launch's processes only (another test run on this domain must not be hit).
    const std::string graph = "launch-" + std::to_string(run.launcher.pid());
    ASSERT_NE(wait_for_process_with_env("TREP_GRAPH=" + graph, "trep_plant_sim"), 0) << run.err();
    std::this_thread::sleep_for(1500ms);  // mid-run: the plant's 4 s run started at once
    const pid_t victim = wait_for_process_with_env("TREP_GRAPH=" + graph, executable);
    ASSERT_NE(victim, 0) << run.err();
    kill(victim, SIGKILL);
    const auto t_kill = std::chrono::steady_clock::now();
    const auto status = run.launcher.wait_for(20s);
    const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_kill).count();
    ASSERT_TRUE(status.has_value());
    const std::string err = run.err();
    EXPECT_NE(*status, 0) << err;
    EXPECT_NE(err.find("process '" + name + "' ended unexpectedly (killed by signal 9"), std::string::npos) << err;
    EXPECT_LT(stop_s, 2.0) << "the graph is down within 2 s of the kill\n" << err;
    EXPECT_EQ(err.find("did not stop within"), std::string::npos) << "no process needed a SIGKILL\n" << err;
    for (const pid_t left : processes_of_graph(graph))
      ADD_FAILURE() << "left running: " << left << " " << read_file("/proc/" + std::to_string(left) + "/cmdline");
  }
  EXPECT_EQ(leaked_since(baseline, kDomainKill), std::set<std::string>())
      << "what the killed processes left in /dev/shm was removed";
}

// An intruder on the domain and in the graph's partition sends commands (huge torques, every seq,
// from before the graph starts): the plant obeys its controller only, counts the intruder's, and
// the run is bit-identical to one in another graph on the same domain without an intruder.
TEST(Supervision, OnlyTheGraphsControllerCommandsItsPlant) {
  const DomainShmGuard shm_guard{kDomainIntruder};
  trep::dds::Participant intruder("intruder", {kDomainIntruder, trep::dds::default_qos_file(), "attacked"});
  trep::dds::Writer<trep::JointCommand, trep::JointCommandPubSubType> commands(intruder, trep::dds::kCommandTopic,
                                                                              trep::dds::kStreamWriterProfile);
  BackgroundLaunch attacked(kDomainIntruder, {"--law", "pivs", "--no-plots", "--graph", "attacked"});
  BackgroundLaunch quiet(kDomainIntruder, {"--law", "pivs", "--no-plots", "--graph", "quiet"});
  trep::JointCommand forged;
  forged.mode(trep::COMMAND_TORQUE);
  forged.tau({5.0, -5.0, 5.0});
  for (std::uint64_t seq = 0; attacked.launcher.running(); ++seq) {
    forged.seq(seq % 2 == 0 ? seq / 2 : 1'000'000 + seq);
    commands.write(forged);
    std::this_thread::sleep_for(200us);
  }
  const auto quiet_status = quiet.launcher.wait_for(60s);
  ASSERT_TRUE(quiet_status.has_value());
  ASSERT_EQ(*attacked.launcher.poll(), 0) << attacked.err();
  ASSERT_EQ(*quiet_status, 0) << quiet.err();
  EXPECT_GT(foreign_commands(attacked.err()), 100u) << attacked.err();
  EXPECT_EQ(foreign_commands(quiet.err()), 0u) << quiet.err();
  const std::string attacked_metrics = read_file(attacked.out.file("metrics.json"));
  EXPECT_FALSE(attacked_metrics.empty());
  EXPECT_EQ(attacked_metrics, read_file(quiet.out.file("metrics.json")));
}
