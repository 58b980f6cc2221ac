// Every process reports its lifecycle on trep/lifecycle: real processes, observed by a reader of
// their graph; a failed start-up ends in FAILED with its reason, a stopped process in FINISHED.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/experiment/run_log.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

// One domain per test so parallel tests never cross-talk.
constexpr int kDomainFailed = 96;
constexpr int kDomainStopped = 97;
constexpr int kDomainPeers = 98;

// Every status of the graph in arrival order.
class StatusLog {
 public:
  StatusLog(int domain, const std::string& graph)
      : participant_("test_lifecycle", {domain, source("deploy/qos.xml"), graph}),
        reader_(participant_, trep::topics::kLifecycle.name, trep::topics::kLifecycle.reader_profile,
                [this](const trep::ProcessStatus& s, const auto&) {
                  std::lock_guard<std::mutex> lock(mutex_);
                  statuses_.push_back(s);
                }) {}

  std::vector<trep::ProcessStatus> of(const std::string& process) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<trep::ProcessStatus> out;
    for (const auto& s : statuses_)
      if (s.process() == process) out.push_back(s);
    return out;
  }
  std::vector<std::string> states_of(const std::string& process) const {
    std::vector<std::string> out;
    for (const auto& s : of(process)) out.push_back(trep::lifecycle::state_name(s.state()));
    return out;
  }
  bool wait_for(const std::string& process, trep::LifecycleState state, std::chrono::milliseconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      for (const auto& s : of(process))
        if (s.state() == state) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<trep::ProcessStatus> statuses_;
  trep::dds::Participant participant_;
  trep::dds::Reader<trep::ProcessStatus, trep::ProcessStatusPubSubType> reader_;
};

// A latched reader gets the newest status when it matches, then every later one: what it saw is
// in lifecycle order and ends in `last`, with `held` (a state the process stayed in) among it.
void expect_lifecycle(const std::vector<std::string>& seen, const std::string& held, const std::string& last) {
  const std::vector<std::string> order = {"starting", "ready", "running", "stopping", "finished", "failed"};
  ASSERT_FALSE(seen.empty());
  auto rank = [&](const std::string& s) { return std::find(order.begin(), order.end(), s) - order.begin(); };
  for (std::size_t i = 1; i < seen.size(); ++i)
    EXPECT_LE(rank(seen[i - 1]), rank(seen[i])) << testing::PrintToString(seen);
  EXPECT_NE(std::find(seen.begin(), seen.end(), held), seen.end()) << testing::PrintToString(seen);
  EXPECT_EQ(seen.back(), last) << testing::PrintToString(seen);
  EXPECT_EQ(std::count(seen.begin(), seen.end(), last), 1) << testing::PrintToString(seen);
}

std::vector<std::string> common_flags(int domain, const std::string& graph) {
  return {"--domain", std::to_string(domain), "--graph", graph, "--qos", source("deploy/qos.xml")};
}

}  // namespace

TEST(Lifecycle, AFailedStartUpEndsInFailedWithItsReason) {
  clean_shm_of_domain(kDomainFailed);
  StatusLog log(kDomainFailed, "lc96");
  // No plant: the trajectory's first state never comes.
  std::vector<std::string> argv = {binary("trajectory/trep_trajectory"), "--start-timeout", "1.5"};
  for (const auto& f : common_flags(kDomainFailed, "lc96")) argv.push_back(f);
  const ProgramResult r = run_program(argv);
  EXPECT_EQ(r.status, 2) << r.err;
  ASSERT_TRUE(log.wait_for("trep_trajectory", trep::LifecycleState::LIFECYCLE_FAILED, 5s))
      << testing::PrintToString(log.states_of("trep_trajectory"));
  expect_lifecycle(log.states_of("trep_trajectory"), "ready", "failed");
  const trep::ProcessStatus last = log.of("trep_trajectory").back();
  EXPECT_NE(last.reason().find("no plan was published"), std::string::npos) << last.reason();
  EXPECT_GT(last.pid(), 0);
  EXPECT_FALSE(last.host().empty());
  clean_shm_of_domain(kDomainFailed);
}

TEST(Lifecycle, AProcessStoppedWhileWaitingEndsInFinishedAndALateReaderSeesIt) {
  clean_shm_of_domain(kDomainStopped);
  std::optional<StatusLog> log(std::in_place, kDomainStopped, "lc97");
  std::vector<std::string> argv = {binary("controller/trep_controller"), "--start-timeout", "30"};
  for (const auto& f : common_flags(kDomainStopped, "lc97")) argv.push_back(f);
  trep::ChildProcess controller("controller", argv);
  ASSERT_TRUE(log->wait_for("trep_controller", trep::LifecycleState::LIFECYCLE_READY, 10s))
      << testing::PrintToString(log->states_of("trep_controller"));
  EXPECT_EQ(log->of("trep_controller").back().reason(), "waiting for the plant, its state and the plan");

  // Latched: a reader that joins now still gets the newest status.
  StatusLog late(kDomainStopped, "lc97");
  EXPECT_TRUE(late.wait_for("trep_controller", trep::LifecycleState::LIFECYCLE_READY, 5s));
  // Another graph on the domain sees nothing of it.
  StatusLog other(kDomainStopped, "lc97-other");
  // The DDS tool shows it.
  const ProgramResult shown = run_program({binary("tools/trep_topic/trep-topic"), "status", "--domain",
                                           std::to_string(kDomainStopped), "--graph", "lc97", "--timeout", "5"});
  EXPECT_EQ(shown.status, 0) << shown.err;
  EXPECT_NE(shown.out.find("trep_controller"), std::string::npos) << shown.out;
  EXPECT_NE(shown.out.find("ready"), std::string::npos) << shown.out;
  EXPECT_NE(shown.out.find("waiting for the plant, its state and the plan"), std::string::npos) << shown.out;

  controller.send_signal(SIGINT);
  const auto status = controller.wait_for(5s);
  ASSERT_TRUE(status);
  EXPECT_EQ(*status, 0);
  ASSERT_TRUE(log->wait_for("trep_controller", trep::LifecycleState::LIFECYCLE_FINISHED, 5s))
      << testing::PrintToString(log->states_of("trep_controller"));
  expect_lifecycle(log->states_of("trep_controller"), "ready", "finished");
  EXPECT_TRUE(other.of("trep_controller").empty());
  clean_shm_of_domain(kDomainStopped);
}

// A plant waits for the readers of its named peers (the supervisor's process table), not for a
// count any reader can fill: a tool that joined first does not stand in for the logger, whose log
// then holds the run from its first state.
TEST(Lifecycle, ThePlantWaitsForItsNamedPeersNotForAnyReader) {
  clean_shm_of_domain(kDomainPeers);
  trep::TempDir dir;
  StatusLog log(kDomainPeers, "lc98");
  trep::dds::Participant tool("trep_topic", {kDomainPeers, source("deploy/qos.xml"), "lc98"});
  std::atomic<int> tool_states{0};
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> tool_reader(
      tool, trep::topics::kPlantState.name, trep::dds::kStreamBestEffortReaderProfile,
      [&](const trep::PlantState&, const auto&) { ++tool_states; });
  const std::string peers = "trep_trajectory,trep_controller,trep_plant_sim,trep_logger";
  auto program = [&](const std::string& exe, std::vector<std::string> args) {
    std::vector<std::string> argv = {binary(exe)};
    for (const auto& f : common_flags(kDomainPeers, "lc98")) argv.push_back(f);
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  };
  trep::ChildProcess trajectory("trajectory", program("trajectory/trep_trajectory", {}), {}, "", dir.file("trajectory.err"));
  trep::ChildProcess controller("controller", program("controller/trep_controller", {"--peers", peers}), {}, "",
                                dir.file("controller.err"));
  // Three readers of the state match without the logger: the trajectory's, the controller's, the tool's.
  trep::ChildProcess plant("plant", program("plant_sim/trep_plant_sim", {"--peers", peers, "--expect-readers", "3"}), {}, "",
                           dir.file("plant.err"));
  ASSERT_TRUE(log.wait_for("trep_plant_sim", trep::LifecycleState::LIFECYCLE_STARTING, 10s));
  std::this_thread::sleep_for(2s);
  const trep::ProcessStatus waiting = log.of("trep_plant_sim").back();
  EXPECT_EQ(waiting.state(), trep::LifecycleState::LIFECYCLE_STARTING) << trep::lifecycle::describe(waiting);
  EXPECT_NE(waiting.reason().find("trep_logger"), std::string::npos) << waiting.reason();
  EXPECT_EQ(tool_states.load(), 0) << "no state may go out before the logger's reader matched";

  const std::string log_file = dir.file("run.mcap");
  trep::ChildProcess logger("logger", program("logger/trep_logger", {"--out", log_file}), {}, dir.file("logger.out"),
                            dir.file("logger.err"));
  const auto plant_status = plant.wait_for(60s);
  ASSERT_TRUE(plant_status) << read_file(dir.file("plant.err"));
  EXPECT_EQ(*plant_status, 0) << read_file(dir.file("plant.err"));
  EXPECT_GT(tool_states.load(), 0);
  controller.stop();
  trajectory.stop();
  EXPECT_EQ(logger.stop(), 0) << read_file(dir.file("logger.err"));
  const trep::experiment::RunLog run = trep::experiment::load_run(log_file);
  ASSERT_FALSE(run.states.empty());
  EXPECT_EQ(run.states.front().seq(), 0u) << "the logger has the run from its first state";
  EXPECT_EQ(run.states.size(), run.diagnostics.size());
  clean_shm_of_domain(kDomainPeers);
}
