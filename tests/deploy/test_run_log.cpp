// A run's log must be of one graph: load_run refuses one that mixes graphs, naming why. It reads the
// log as the log's own IDL defines the types, so a log of another IDL version loads the same.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cmath>

#include "trep/components/temp_dir.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/idl_types.hpp"
#include "trep/inspect/payload.hpp"
#include "trep/inspect/sample_converter.hpp"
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
  const std::uint16_t diagnostics = writer.add_channel(
      writer.add_schema("trep::ControllerDiagnostics", "omgidl", trep::idl::idl_text()), "trep/controller/diagnostics", "cdr", {});
  const std::uint16_t plan_channel =
      writer.add_channel(writer.add_schema("trep::TrajectoryPlan", "omgidl", trep::idl::idl_text()), "trep/trajectory", "cdr", {});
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

// `bytes` of this build's `type_name` as `idl` lays the type out (members it lacks are dropped).
std::vector<std::uint8_t> encoded_as(const std::string& idl, const std::string& type_name, const std::vector<std::uint8_t>& bytes) {
  if (idl == trep::idl::idl_text()) return bytes;
  const trep::inspect::SampleConverter to_idl(trep::inspect::compiled_type(type_name), trep::inspect::type_from_idl(idl, type_name), {});
  return to_idl.convert(bytes.data(), bytes.size());
}

// Made-up periods that exercise every member the analysis reads.
trep::PlantState state_of(std::uint64_t seq) {
  trep::PlantState s;
  s.seq(seq);
  s.stamp_s(0.1 + 1e-3 * static_cast<double>(seq));
  const double k = static_cast<double>(seq);
  s.q({0.1 * std::sin(k), 0.2 * std::cos(k), 0.3});
  s.dq({std::sin(0.1 * k), -0.5, 1.0 / 3.0});
  s.ddq({1e-3 * k, 2.0, -3.0});
  s.tau_applied({0.7, -0.1 * k, 0.01});
  s.base_x_m(1e-3 * std::sin(0.37 * k));
  s.base_ddx_m_s2(-0.25 * k);
  s.late_commands(seq / 10);
  return s;
}

trep::ControllerDiagnostics diagnostics_of(std::uint64_t seq) {
  const trep::PlantState s = state_of(seq);
  trep::ControllerDiagnostics d;
  d.seq(seq);
  d.stamp_s(s.stamp_s());
  d.plan_time_s(1e-3 * static_cast<double>(seq));
  d.law("pivs");
  d.x({0.1 + s.q()[0], 0.2});
  d.tip_error({1e-4 * std::cos(static_cast<double>(seq)), -2e-5});
  d.base_x_m(s.base_x_m());
  d.ddq(s.ddq());
  d.tau_applied(s.tau_applied());
  d.det_jjt(1e-4 + 1e-6 * static_cast<double>(seq));
  d.plant_safe_stop(seq == 77);
  return d;
}

// A run's log (plan, 100 states and diagnostics) whose schemas carry `idl`, the messages laid out as it says.
std::string write_run(const trep::TempDir& dir, const std::string& name, const std::string& idl) {
  const std::string path = dir.file(name);
  trep::mcap::Writer writer(path, {});
  auto channel = [&](const char* type, const char* topic) {
    return writer.add_channel(writer.add_schema(type, "omgidl", idl), topic, "cdr", {{"dds_type", type}});
  };
  const std::uint16_t states = channel("trep::PlantState", "trep/plant/state");
  const std::uint16_t diagnostics = channel("trep::ControllerDiagnostics", "trep/controller/diagnostics");
  const std::uint16_t plans = channel("trep::TrajectoryPlan", "trep/trajectory");
  trep::trajectory::Plan plan = trep::trajectory::start_at("test", {0.1, 0.2});
  trep::trajectory::append_line(plan, {0.15, 0.2}, 0.05);
  trep::trajectory::append_hold(plan, 0.05);
  std::uint32_t sequence = 0;
  auto write = [&](std::uint16_t channel_id, const char* type, const std::vector<std::uint8_t>& bytes) {
    const auto encoded = encoded_as(idl, type, bytes);
    writer.write(channel_id, sequence, sequence, sequence, encoded.data(), encoded.size());
    ++sequence;
  };
  write(plans, "trep::TrajectoryPlan", cdr<trep::TrajectoryPlanPubSubType>(trep::trajectory::to_message(plan, 1)));
  for (std::uint64_t seq = 0; seq < 100; ++seq) {
    write(states, "trep::PlantState", cdr<trep::PlantStatePubSubType>(state_of(seq)));
    write(diagnostics, "trep::ControllerDiagnostics", cdr<trep::ControllerDiagnosticsPubSubType>(diagnostics_of(seq)));
  }
  writer.close();
  return path;
}

// idl/trep.idl with `line` (found by `anchor`) replaced by `replacement`.
std::string edited_idl(const std::string& anchor, const std::string& replacement) {
  std::string idl = trep::idl::idl_text();
  const std::size_t at = idl.find(anchor);
  EXPECT_NE(at, std::string::npos) << anchor;
  if (at == std::string::npos) return idl;
  const std::size_t begin = idl.rfind('\n', at) + 1, end = idl.find('\n', at) + 1;
  return idl.replace(begin, end - begin, replacement);
}

// A later IDL: a member inserted at the front of the state and of the diagnostics, the plan's origin moved last.
std::string later_idl() {
  std::string idl = edited_idl("struct PlantState {", "  struct PlantState {\n    double recorded_offset_m;\n");
  idl = idl.replace(idl.find("  struct ControllerDiagnostics {\n"), 34, "  struct ControllerDiagnostics {\n    string build_id;\n");
  const std::size_t origin = idl.find("    double t_origin_s;");
  const std::size_t origin_end = idl.find('\n', origin) + 1;
  const std::string origin_line = idl.substr(origin, origin_end - origin);
  idl.erase(origin, origin_end - origin);
  const std::size_t segments = idl.find("    sequence<TrajectorySegment> segments;\n");
  return idl.insert(segments + std::string("    sequence<TrajectorySegment> segments;\n").size(), origin_line);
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

TEST(LoadRun, ALogOfALaterIdlLoadsAsWhatItRecorded) {
  trep::TempDir dir;
  const std::string later = later_idl();
  ASSERT_NE(later, trep::idl::idl_text());
  const trep::experiment::RunLog current = trep::experiment::load_run(write_run(dir, "current.mcap", trep::idl::idl_text()));
  const std::string later_log = write_run(dir, "later.mcap", later);
  const trep::experiment::RunLog run = trep::experiment::load_run(later_log);
  ASSERT_EQ(run.states.size(), 100u);
  ASSERT_EQ(run.diagnostics.size(), 100u);
  for (std::size_t k = 0; k < run.states.size(); ++k) {
    EXPECT_EQ(cdr<trep::PlantStatePubSubType>(run.states[k]), cdr<trep::PlantStatePubSubType>(current.states[k])) << k;
    EXPECT_EQ(cdr<trep::ControllerDiagnosticsPubSubType>(run.diagnostics[k]),
              cdr<trep::ControllerDiagnosticsPubSubType>(current.diagnostics[k])) << k;
  }
  EXPECT_EQ(run.law, "pivs");
  ASSERT_TRUE(run.plan);
  EXPECT_EQ(run.plan->segments.size(), current.plan->segments.size());
  EXPECT_EQ(run.motion_end_s, current.motion_end_s);
  EXPECT_EQ(trep::experiment::metrics_json({{"r", trep::experiment::metrics_of(run)}}),
            trep::experiment::metrics_json({{"r", trep::experiment::metrics_of(current)}}));

  // This build's types alone misread every sample of that log (or refuse it).
  std::size_t read_right = 0, messages = 0;
  trep::mcap::read_file(later_log, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    if (c.topic != "trep/controller/diagnostics") return;
    trep::ControllerDiagnostics d;
    ++messages;
    if (trep::inspect::decode_typed<trep::ControllerDiagnosticsPubSubType>(m.data, d) &&
        cdr<trep::ControllerDiagnosticsPubSubType>(d) == cdr<trep::ControllerDiagnosticsPubSubType>(diagnostics_of(d.seq())))
      ++read_right;
  });
  EXPECT_EQ(messages, 100u);
  EXPECT_EQ(read_right, 0u);
}

TEST(LoadRun, AMemberTheAnalysisReadsMissingFromTheLogsIdlIsNamed) {
  trep::TempDir dir;
  const std::string path = write_run(dir, "old.mcap", edited_idl("double det_jjt;", ""));
  EXPECT_EQ(load_error(path), path + ": trep/controller/diagnostics: trep::ControllerDiagnostics.det_jjt: not in the "
                                     "recorded type (the analysis reads it)");
  // One it does not read may be missing.
  EXPECT_EQ(load_error(write_run(dir, "older.mcap", edited_idl("double det_jvs;", ""))), "");
}

TEST(LoadRun, IdlThatDoesNotParseIsNamed) {
  trep::TempDir dir;
  const std::string path = dir.file("bad.mcap");
  {
    trep::mcap::Writer writer(path, {});
    const auto channel = writer.add_channel(writer.add_schema("trep::ControllerDiagnostics", "omgidl", "module trep { struct"),
                                            "trep/controller/diagnostics", "cdr", {});
    const auto bytes = cdr<trep::ControllerDiagnosticsPubSubType>(diagnostics_of(0));
    writer.write(channel, 0, 1, 1, bytes.data(), bytes.size());
  }
  const std::string error = load_error(path);
  EXPECT_EQ(error.rfind(path + ": trep/controller/diagnostics: the log's IDL for trep::ControllerDiagnostics: IDL line 1:", 0), 0u)
      << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}
