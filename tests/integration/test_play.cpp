// trep-log play: a recorded run published again reaches a reader of the replay graph sample for
// sample as recorded, in order and at the asked rate; what would move a robot stays out of a live
// graph unless forced; bad options are one line and exit 2.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <mutex>
#include <thread>

#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/experiment/run_log.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

// One domain per test so parallel tests never cross-talk.
constexpr int kDomain = 99;

}  // namespace

TEST(TrepLogPlay, ReplaysEveryRecordedStateInOrderIntoTheReplayGraph) {
  clean_shm_of_domain(kDomain);
  trep::TempDir dir;
  const ProgramResult launch = run_program(launcher_argv(dir.path(), kDomain, {"--law", "pivs", "--no-plots"}));
  ASSERT_EQ(launch.status, 0) << launch.err;
  const std::string log_file = dir.file("pivs.mcap");
  const trep::experiment::RunLog recorded = trep::experiment::load_run(log_file);
  ASSERT_EQ(recorded.states.size(), 4000u);

  std::mutex mutex;
  std::vector<trep::PlantState> received;
  std::size_t diagnostics = 0;
  trep::dds::Participant viewer("test_viewer", {kDomain, source("deploy/qos.xml"), "replay"});
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> states(
      viewer, trep::topics::kPlantState.name, trep::topics::kPlantState.reader_profile,
      [&](const trep::PlantState& s, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        received.push_back(s);
      });
  trep::dds::Reader<trep::ControllerDiagnostics, trep::ControllerDiagnosticsPubSubType> diag(
      viewer, trep::topics::kDiagnostics.name, trep::topics::kDiagnostics.reader_profile,
      [&](const trep::ControllerDiagnostics&, const auto&) {
        std::lock_guard<std::mutex> lock(mutex);
        ++diagnostics;
      });
  // Another graph on the domain sees nothing of the replay.
  trep::dds::Participant live("test_live", {kDomain, source("deploy/qos.xml"), "live"});
  std::atomic<int> live_states{0};
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> live_reader(
      live, trep::topics::kPlantState.name, trep::topics::kPlantState.reader_profile,
      [&](const trep::PlantState&, const auto&) { ++live_states; });

  const auto t0 = std::chrono::steady_clock::now();
  const ProgramResult play =
      run_program({binary("tools/trep_log/trep-log"), "play", log_file, "--domain", std::to_string(kDomain), "--rate", "2",
                   "--topics", "trep/plant/state,trep/controller/diagnostics", "--wait", "10"});
  const double play_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(play.status, 0) << play.err;
  EXPECT_NE(play.out.find("8000 of 8000 messages to graph replay"), std::string::npos) << play.out;
  // The recorded span is the run's wall time (lockstep runs faster than its plant's clock); at rate 2, half of it.
  const double span_s = static_cast<double>(recorded.info.end_time_ns - recorded.info.start_time_ns) * 1e-9;
  EXPECT_GT(play_s, span_s / 2 * 0.9) << "span " << span_s << " s";
  std::this_thread::sleep_for(500ms);
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(received.size(), recorded.states.size());
  EXPECT_EQ(diagnostics, recorded.diagnostics.size());
  for (std::size_t k = 0; k < received.size(); ++k) {
    ASSERT_EQ(received[k].seq(), recorded.states[k].seq()) << k;
    ASSERT_EQ(received[k].q(), recorded.states[k].q()) << k;  // the recorded bytes, bit for bit
    ASSERT_EQ(received[k].base_x_m(), recorded.states[k].base_x_m()) << k;
  }
  EXPECT_EQ(live_states.load(), 0);
  clean_shm_of_domain(kDomain);
}

TEST(TrepLogPlay, RefusesWhatMovesARobotIntoALiveGraphAndBadOptions) {
  trep::TempDir dir;
  // A log of two real channels is enough here: the refusal comes before any sample.
  const ProgramResult launch = run_program(launcher_argv(dir.path(), kDomain, {"--law", "pinv", "--no-plots"}));
  ASSERT_EQ(launch.status, 0) << launch.err;
  const std::string log_file = dir.file("pinv.mcap");
  const std::string tlog = binary("tools/trep_log/trep-log");
  auto expect_refused = [](const ProgramResult& r, const std::string& text) {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  expect_refused(run_program({tlog, "play", log_file, "--domain", std::to_string(kDomain), "--graph", "launch-1"}),
                 "trep/plant/state moves the robot: it is replayed into graph 'launch-1' only with --force");
  expect_refused(run_program({tlog, "play", log_file, "--rate", "0"}), "--rate");
  expect_refused(run_program({tlog, "play", log_file, "--rate", "nan"}), "--rate");
  expect_refused(run_program({tlog, "play", log_file, "--topics", "trep/nothing"}), "--topics: trep/nothing is not in");
  expect_refused(run_program({tlog, "play", dir.file("missing.mcap")}), "missing.mcap");
  clean_shm_of_domain(kDomain);
}
