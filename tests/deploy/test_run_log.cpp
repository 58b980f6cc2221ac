// A run's log must be of one graph: load_run refuses one that mixes graphs, naming why.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "trep/components/temp_dir.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/logger/export.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/logger/recorder.hpp"
#include "trep/trajectory/plan_message.hpp"

namespace {

template <class PubSub, class Msg>
std::vector<std::uint8_t> cdr(Msg msg) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&msg)());
  EXPECT_TRUE(type.serialize(&msg, &payload));
  return {payload.data, payload.data + payload.length};
}

// A log of `periods` diagnostics (seqs from `seqs`), one plan, and the recorder's sources record.
std::string write_log(const trep::TempDir& dir, const std::vector<std::uint64_t>& seqs, int plans,
                      const std::string& diagnostics_writers) {
  const std::string path = dir.file("run.mcap");
  trep::mcap::Writer writer(path, {});
  const std::uint16_t schema = writer.add_schema("trep::X", "omgidl", "");
  const std::uint16_t diagnostics = writer.add_channel(schema, "trep/controller/diagnostics", "cdr", {});
  const std::uint16_t plan_channel = writer.add_channel(schema, "trep/trajectory", "cdr", {});
  trep::trajectory::Plan plan = trep::trajectory::start_at("test", {0.1, 0.2});
  trep::trajectory::append_line(plan, {0.15, 0.2}, 1.0);
  trep::trajectory::append_hold(plan, 1.0);
  const auto plan_bytes = cdr<trep::TrajectoryPlanPubSubType>(trep::trajectory::to_message(plan, 1));
  std::uint32_t sequence = 0;
  for (int i = 0; i < plans; ++i)
    writer.write(plan_channel, sequence++, 1, 1, plan_bytes.data(), plan_bytes.size());
  for (std::uint64_t seq : seqs) {
    trep::ControllerDiagnostics d;
    d.seq(seq);
    d.plan_time_s(1e-3 * static_cast<double>(seq));
    d.law("pivs");
    const auto bytes = cdr<trep::ControllerDiagnosticsPubSubType>(d);
    writer.write(diagnostics, sequence++, 2 + seq, 2 + seq, bytes.data(), bytes.size());
  }
  writer.add_metadata(trep::logger::kSourcesMetadata, {{"trep/controller/diagnostics", diagnostics_writers}});
  writer.close();
  return path;
}

std::string load_error(const std::string& path) {
  try {
    trep::experiment::load_run(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LoadRun, AcceptsTheLogOfOneGraph) {
  trep::TempDir dir;
  EXPECT_EQ(load_error(write_log(dir, {0, 1, 2, 3}, 1, "1")), "");
}

TEST(LoadRun, RefusesARepeatedSeq) {
  trep::TempDir dir;
  EXPECT_NE(load_error(write_log(dir, {0, 1, 1, 2, 2, 3}, 1, "1"))
                .find("2 samples of trep/controller/diagnostics repeat a seq: the log mixes several graphs"),
            std::string::npos);
}

TEST(LoadRun, RefusesSeveralWritersOfATopicTheMetricsRead) {
  trep::TempDir dir;
  EXPECT_NE(load_error(write_log(dir, {0, 1, 2, 3}, 1, "2"))
                .find("trep/controller/diagnostics had 2 writers: the log mixes several graphs"),
            std::string::npos);
}

TEST(LoadRun, RefusesSeveralPlans) {
  trep::TempDir dir;
  EXPECT_NE(load_error(write_log(dir, {0, 1, 2, 3}, 2, "1")).find("2 trajectory plans recorded"), std::string::npos);
}

TEST(LoadRun, MetadataRecordsRoundTripAndSurviveRecover) {
  trep::TempDir dir;
  const trep::mcap::FileInfo info = trep::mcap::read_file(write_log(dir, {0}, 1, "1"));
  EXPECT_TRUE(info.complete) << info.error;
  ASSERT_EQ(info.metadata.size(), 1u);
  EXPECT_EQ(info.metadata[0].first, trep::logger::kSourcesMetadata);
  EXPECT_EQ(info.metadata[0].second.at("trep/controller/diagnostics"), "1");
  trep::mcap::recover(dir.file("run.mcap"), dir.file("recovered.mcap"));
  const trep::mcap::FileInfo recovered = trep::mcap::read_file(dir.file("recovered.mcap"));
  ASSERT_EQ(recovered.metadata.size(), 1u) << "recover keeps the metadata records";
  EXPECT_EQ(recovered.metadata[0], info.metadata[0]);
}

TEST(Plots, TickStepsAreOneTwoOrFiveTimesAPowerOfTenAndNeverCrowd) {
  EXPECT_DOUBLE_EQ(trep::experiment::axis_tick_step(0.3, 6), 0.05);
  EXPECT_DOUBLE_EQ(trep::experiment::axis_tick_step(0.3, 3), 0.1);
  EXPECT_DOUBLE_EQ(trep::experiment::axis_tick_step(1.0, 5), 0.2);
  EXPECT_DOUBLE_EQ(trep::experiment::axis_tick_step(0.02, 2), 0.01);
  EXPECT_DOUBLE_EQ(trep::experiment::axis_tick_step(0.021, 2), 0.02);
  for (const double range : {1e-4, 0.0137, 0.42, 3.0, 77.0})
    for (int ticks = 1; ticks <= 9; ++ticks) {
      const double step = trep::experiment::axis_tick_step(range, ticks);
      EXPECT_LE(range / step, ticks * (1 + 1e-9)) << range << " " << ticks;
      EXPECT_GT(range / step, ticks / 2.5 - 1e-9) << range << " " << ticks;  // not needlessly coarse
    }
}
