// The logger in the real graph: every sample recorded once, a complete indexed file whose metrics
// equal the run's, crash safety under SIGKILL, a stalled recorder (reliable: back-pressure, no loss;
// best-effort: exact miss count), the reference TypeScript reader, trep-log's errors.
#include <gtest/gtest.h>
#include <signal.h>
#include <trepPubSubTypes.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <future>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <thread>

#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/experiment/run_log.hpp"
#include "trep/logger/export.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/logger/recorder.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {

constexpr int kDomainRecording = 76;
constexpr int kDomainKill = 77;
constexpr int kDomainStallReliable = 79;
constexpr int kDomainStallBestEffort = 80;
constexpr double kMaxUnflushed_s = 0.100;  // the chunk duration bound of the issue

// A writer in this process floods a real trep_logger that is stopped (SIGSTOP) for `stall`.
struct StallRun {
  std::uint64_t sent = 0;
  double stalled_writes_s = 0;            // how long the writes during the stall took
  std::multiset<std::uint64_t> recorded;  // PlantState.seq of every state in the file
  std::string logger_out;
  int logger_status = -1;
};

StallRun record_through_a_stall(int domain, bool best_effort, std::chrono::milliseconds stall) {
  using namespace std::chrono;
  TempDir dir;
  const std::string file = dir.file("stall.mcap");
  std::vector<std::string> argv{binary("logger/trep_logger"), "--out", file, "--domain", std::to_string(domain)};
  if (best_effort) argv.push_back("--best-effort");
  StallRun run;
  {
    trep::ChildProcess logger("trep_logger", argv, {{"TREP_DOMAIN", std::to_string(domain)}}, dir.file("out"),
                              dir.file("err"));
    trep::dds::DdsOptions dds{domain, source("deploy/qos.xml")};
    trep::dds::Participant participant("test_stall", dds);
    trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType> writer(participant, trep::dds::kPlantStateTopic,
                                                                          trep::dds::kStreamWriterProfile);
    if (!writer.wait_for_readers(1, seconds(20))) throw std::runtime_error("the logger did not match");
    trep::PlantState msg;
    auto send = [&](std::uint64_t n, microseconds pause) {
      for (std::uint64_t k = 0; k < n; ++k, ++run.sent) {
        msg.seq(run.sent);
        // A write that waited out its blocking time (1 s: a loaded machine drains slowly after
        // SIGCONT) was not taken: it is written again, so the count still says what was sent.
        int attempts = 0;
        while (!writer.write(msg))
          if (++attempts == 10) throw std::runtime_error("write " + std::to_string(run.sent) + " failed 10 times");
        if (pause.count() > 0) std::this_thread::sleep_for(pause);
      }
    };
    send(500, milliseconds(1));  // the scenario's pace, until the logger's reader has matched too
    logger.send_signal(SIGSTOP);
    // A future joins in its destructor: the logger is resumed even if a write throws.
    auto resume = std::async(std::launch::async, [&] {
      std::this_thread::sleep_for(stall);
      logger.send_signal(SIGCONT);
    });
    const auto t0 = steady_clock::now();
    send(30000, microseconds(0));  // more than the shared-memory port queue (8192) and the history (5000)
    run.stalled_writes_s = duration<double>(steady_clock::now() - t0).count();
    resume.get();
    send(500, milliseconds(1));
    writer.wait_for_acknowledgments(seconds(10));
    run.logger_status = logger.stop(seconds(10));
  }
  run.logger_out = read_file(dir.file("out"));
  trep::mcap::read_file(file, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    if (c.topic != trep::dds::kPlantStateTopic || m.data.size() < 12) return;
    std::uint64_t seq = 0;
    std::memcpy(&seq, m.data.data() + 4, sizeof seq);  // PlantState.seq, after the encapsulation header
    run.recorded.insert(seq);
  });
  return run;
}

}  // namespace

TEST(Logger, ReliableRecorderBackPressuresAStallAndLosesNothing) {
  const DomainShmGuard shm_guard{kDomainStallReliable};
  const StallRun run = record_through_a_stall(kDomainStallReliable, false, std::chrono::milliseconds(300));
  ASSERT_EQ(run.logger_status, 0) << run.logger_out;
  EXPECT_GE(run.stalled_writes_s, 0.25) << "the writer should have waited for the stopped logger";
  EXPECT_EQ(run.recorded.size(), run.sent);
  for (std::uint64_t k = 0; k < run.sent; ++k) ASSERT_EQ(run.recorded.count(k), 1u) << "seq " << k;
  EXPECT_EQ(run.logger_out.find("missed"), std::string::npos) << run.logger_out;
  EXPECT_EQ(run.logger_out.find("before the first"), std::string::npos) << run.logger_out;
  EXPECT_TRUE(processes_on_domain(kDomainStallReliable).empty());
}

TEST(Logger, BestEffortRecorderNeverBlocksAndCountsExactlyWhatItMissed) {
  const DomainShmGuard shm_guard{kDomainStallBestEffort};
  const StallRun run = record_through_a_stall(kDomainStallBestEffort, true, std::chrono::milliseconds(2000));
  ASSERT_EQ(run.logger_status, 0) << run.logger_out;
  // Fast DDS holds a write once, ~0.3 s (0.7 s on a loaded machine), when the stopped reader's
  // shared-memory port is full; it never waits for the reader itself, as a reliable one makes it.
  EXPECT_LT(run.stalled_writes_s, 1.0) << "a best-effort reader must not hold the writer for the 2 s stall";
  std::smatch m;
  const std::regex state_line(R"(trep/plant/state\s+(\d+)(?:\s+\((\d+) missed\))?(?:\s+\((\d+) published before)?)");
  ASSERT_TRUE(std::regex_search(run.logger_out, m, state_line)) << run.logger_out;
  const std::uint64_t received = std::stoull(m[1]);
  const std::uint64_t missed = m[2].matched ? std::stoull(m[2]) : 0;
  const std::uint64_t before_first = m[3].matched ? std::stoull(m[3]) : 0;
  EXPECT_EQ(received, run.recorded.size());
  EXPECT_EQ(std::set<std::uint64_t>(run.recorded.begin(), run.recorded.end()).size(), run.recorded.size());
  EXPECT_GT(missed, 1000u) << "the stall overflowed the port queue: samples were lost\n" << run.logger_out;
  EXPECT_EQ(received + missed + before_first, run.sent) << run.logger_out;
  EXPECT_NE(run.logger_out.find("samples missed"), std::string::npos) << run.logger_out;
  EXPECT_TRUE(processes_on_domain(kDomainStallBestEffort).empty());
}

TEST(Logger, RecordsEverySampleOnceAndTheLogGivesTheRunsMetrics) {
  TempDir out;
  const ProgramResult run = run_program(launcher_argv(out.path(), kDomainRecording, {"--law", "pivs"}));
  ASSERT_EQ(run.status, 0) << run.err;
  const std::string file = out.file("pivs.mcap");
  EXPECT_NE(run.out.find(file), std::string::npos) << "the run says where the file went:\n" << run.out;
  EXPECT_NE(run.out.find("trep/plant/state"), std::string::npos) << run.out;
  EXPECT_EQ(run.out.find("missed"), std::string::npos) << "lockstep lets the logger miss nothing:\n" << run.out;
  EXPECT_EQ(run.out.find("before the first"), std::string::npos) << run.out;

  std::map<std::string, std::multiset<std::uint64_t>> seqs;
  const trep::experiment::RunLog log = trep::experiment::load_run(file);
  EXPECT_TRUE(log.info.complete);
  EXPECT_GT(log.info.chunks, 1u);
  for (const auto& s : log.states) seqs["state"].insert(s.seq());
  for (const auto& d : log.diagnostics) seqs["diagnostics"].insert(d.seq());
  constexpr std::uint64_t kSteps = 4000;
  for (const auto& [topic, set] : seqs) {
    EXPECT_EQ(set.size(), kSteps) << topic;
    for (std::uint64_t k = 0; k < kSteps; ++k) EXPECT_EQ(set.count(k), 1u) << topic << " seq " << k;
  }
  EXPECT_TRUE(log.plan.has_value());
  // The online base estimate is logged and lands within 5 % of the model's sqrt(K_b / H_b).
  ASSERT_TRUE(log.base_estimate.has_value());
  EXPECT_TRUE(log.base_estimate->valid());
  const trep::model::TrepModel model = trep::model::load_model(source("model/trep_r.yaml"));
  const double f_model = std::sqrt(model.params.base_stiffness_n_m / model.params.total_mass_kg()) / (2 * M_PI);
  EXPECT_NEAR(log.base_estimate->natural_frequency_hz(), f_model, 0.05 * f_model);
  // The recorded payloads are the DDS serialized data with their encapsulation header.
  trep::mcap::read_file(file, [](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    ASSERT_GE(m.data.size(), 4u);
    EXPECT_EQ(m.data[0], 0x00) << c.topic;
    EXPECT_EQ(m.data[1], 0x01) << c.topic << ": CDR little-endian";
    EXPECT_EQ(c.message_encoding, "cdr");
  });
  // A simulated lockstep run is logged on the plant's clock: each per-period sample at its
  // stamp_s, the plan (published before the first state) at 0, so a viewer replays it at its pace.
  bool sim_clock = false;
  for (const auto& [name, entries] : log.info.metadata)
    if (name == trep::logger::kRecordingMetadata && entries.count("clock")) sim_clock = entries.at("clock") == "sim";
  EXPECT_TRUE(sim_clock);
  EXPECT_EQ(log.info.end_time_ns - log.info.start_time_ns, 3'999'000'000u);
  std::size_t stamped = 0;
  trep::mcap::read_file(file, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    if (c.topic == trep::topics::kTrajectory.name) {
      EXPECT_EQ(m.log_time_ns, 0u);
    }
    if (c.topic != trep::topics::kPlantState.name && c.topic != trep::topics::kDiagnostics.name &&
        c.topic != trep::topics::kCommand.name)
      return;
    double stamp_s = 0;
    std::memcpy(&stamp_s, m.data.data() + 12, sizeof stamp_s);  // after the header and the seq
    ASSERT_EQ(m.log_time_ns, static_cast<std::uint64_t>(std::llround(stamp_s * 1e9))) << c.topic;
    ++stamped;
  });
  EXPECT_EQ(stamped, 3 * kSteps);

  const ProgramResult metrics = run_program({binary("tools/trep_log/trep-log"), "metrics", file});
  ASSERT_EQ(metrics.status, 0) << metrics.err;
  const json from_log = json::parse(metrics.out);
  const json from_run = json::parse(read_file(out.file("metrics.json")));
  EXPECT_EQ(from_log, from_run);
  for (const char* panel : {"fig6a_joint_angles.png", "fig6b_joint_accelerations.png", "fig6c_base_displacement.png",
                            "fig6d_det_jjt.png", "fig6e_tip_error.png", "fig6f_paths.png"})
    EXPECT_GT(std::filesystem::file_size(out.file(panel)), 10000u) << panel;

  const ProgramResult info = run_program({binary("tools/trep_log/trep-log"), "info", file});
  EXPECT_EQ(info.status, 0) << info.err;
  EXPECT_NE(info.out.find("complete:    yes"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("trep::ControllerDiagnostics"), std::string::npos) << info.out;

  const ProgramResult csv = run_program({binary("tools/trep_log/trep-log"), "export", file, "--topic", "trep/plant/state"});
  ASSERT_EQ(csv.status, 0) << csv.err;
  EXPECT_EQ(csv.out.substr(0, csv.out.find('\n')),
            "log_time_ns,seq,stamp_s,q[0],q[1],q[2],dq[0],dq[1],dq[2],base_x_m,base_dx_m_s,base_ddx_m_s2,ddq[0],ddq[1],ddq[2],"
            "tau_applied[0],tau_applied[1],tau_applied[2],torque_limited,late_commands,source,safe_stop");
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), static_cast<long>(kSteps + 1));

  // What Foxglove does: the reference MCAP library reads the index and decodes every message.
  const ProgramResult node = run_program({"/usr/bin/env", "node", source("tests/interop/read_mcap.mjs"), file});
  ASSERT_EQ(node.status, 0) << node.err;
  const json summary = json::parse(node.out);
  EXPECT_EQ(summary.at("counts").at("trep/plant/state").get<int>(), 4000);
  EXPECT_EQ(summary.at("counts").at("trep/controller/command").get<int>(), 4000);
  EXPECT_EQ(summary.at("counts").at("trep/controller/diagnostics").get<int>(), 4000);
  EXPECT_EQ(summary.at("counts").at("trep/trajectory").get<int>(), 1);
  EXPECT_EQ(summary.at("counts").at("trep/controller/base_estimate").get<int>(), 40);
  EXPECT_EQ(summary.at("first_state_seq").get<int>(), 0);
  EXPECT_NEAR(summary.at("first_state_q")[0].get<double>(), 139.6 * M_PI / 180, 1e-12);
}

TEST(Logger, SurvivesSigkillUpToTheLastChunkAndRecovers) {
  const DomainShmGuard shm_guard{kDomainKill};
  BackgroundLaunch run(kDomainKill, {"--law", "pivs", "--clock", "realtime", "--no-plots"});
  const TempDir& out = run.out;
  const pid_t logger = wait_for_process(kDomainKill, "trep_logger");
  ASSERT_NE(logger, 0) << run.err();
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // mid-run in real time
  const auto killed_at = std::chrono::system_clock::now();
  kill(logger, SIGKILL);
  const auto status = run.launcher.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(status.has_value());
  EXPECT_NE(*status, 0) << "the launcher reports the dead logger";
  EXPECT_NE(run.err().find("process 'logger' ended unexpectedly"), std::string::npos);

  const std::string active = out.file("pivs.mcap.active");
  ASSERT_TRUE(std::filesystem::exists(active));
  std::uint64_t last_log_ns = 0, messages = 0;
  const trep::mcap::FileInfo info = trep::mcap::read_file(active, [&](const auto&, const trep::mcap::Message& m) {
    last_log_ns = std::max(last_log_ns, m.log_time_ns);
    ++messages;
  });
  EXPECT_FALSE(info.complete);
  ASSERT_GT(messages, 0u);
  const double kill_s =
      std::chrono::duration<double>(killed_at.time_since_epoch()).count();
  EXPECT_LE(kill_s - last_log_ns * 1e-9, kMaxUnflushed_s) << "data lost before the kill";

  const ProgramResult recovered = run_program({binary("tools/trep_log/trep-log"), "recover", active});
  ASSERT_EQ(recovered.status, 0) << recovered.err;
  const trep::mcap::FileInfo fixed = trep::mcap::read_file(out.file("pivs.mcap"));
  EXPECT_TRUE(fixed.complete);
  EXPECT_EQ(fixed.messages, messages);
  const ProgramResult node = run_program({"/usr/bin/env", "node", source("tests/interop/read_mcap.mjs"), out.file("pivs.mcap")});
  EXPECT_EQ(node.status, 0) << node.err;
}

TEST(Logger, TrepLogBadInputIsOneLineAndNonZero) {
  TempDir dir;
  auto expect_error = [](const ProgramResult& r, const std::string& needle) {
    EXPECT_NE(r.status, 0);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  };
  const std::string tool = binary("tools/trep_log/trep-log");
  expect_error(run_program({tool, "info", dir.file("missing.mcap")}), "missing.mcap");
  write_file(dir.file("text.mcap"), "this is not an MCAP file at all\n");
  expect_error(run_program({tool, "info", dir.file("text.mcap")}), "text.mcap");
  expect_error(run_program({tool, "metrics", dir.file("text.mcap")}), "text.mcap");

  // A real log, cut in the middle.
  {
    trep::mcap::Writer w(dir.file("full.mcap"), {});
    const auto schema = w.add_schema("trep::PlantState", "omgidl", "module trep { struct PlantState { double x; }; };");
    const auto channel = w.add_channel(schema, "trep/plant/state", "cdr", {});
    std::vector<std::uint8_t> payload = {0, 1, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8};
    for (std::uint32_t i = 0; i < 5000; ++i) w.write(channel, i, 1000000ull * i, 1000000ull * i, payload.data(), payload.size());
  }
  const std::string full = read_file(dir.file("full.mcap"));
  write_file(dir.file("cut.mcap"), full.substr(0, full.size() / 2));
  expect_error(run_program({tool, "info", dir.file("cut.mcap")}), "recover");
  expect_error(run_program({tool, "export", dir.file("cut.mcap"), "--topic", "trep/plant/state"}), "truncated");
  expect_error(run_program({tool, "export", dir.file("full.mcap"), "--topic", "trep/nope"}), "no topic 'trep/nope'");
  const ProgramResult help = run_program({tool, "export", "--help"});
  EXPECT_EQ(help.status, 0);
}
