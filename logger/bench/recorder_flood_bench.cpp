// trep_logger_flood_bench: floods a real trep_logger process with PlantState samples (or, with
// --mix, state, command and diagnostics in turn) at a multiple of the scenario's message rate and
// reports what it recorded: messages/s, drops, file size and compression ratio (--json: to a file
// too, for trep_bench). A benchmark (prints figures), not a test.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <trepPubSubTypes.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <set>
#include <thread>

#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shm_files.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/logger/mcap.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The scenario publishes state, command and diagnostics once per 1 ms period.
constexpr double kScenarioRate_msg_s = 3000.0;
// Warm-up samples carry seq >= this, flood samples 0, 1, ...: the two are counted apart.
constexpr std::uint64_t kWarmupSeq = 1ull << 62;

void fill(trep::PlantState& msg, std::uint64_t seq, std::uint64_t k) {
  msg.seq(seq);
  msg.stamp_s(static_cast<double>(k) * 1e-3);
  msg.q({std::sin(k * 1e-3), std::cos(k * 1e-3), 0.5});
  msg.base_x_m(1e-3 * std::sin(k * 0.02));
}
void fill(trep::JointCommand& msg, std::uint64_t seq, std::uint64_t k) {
  msg.seq(seq);
  msg.stamp_s(static_cast<double>(k) * 1e-3);
  msg.tau({std::sin(k * 1e-3), 0.1, -0.2});
}
void fill(trep::ControllerDiagnostics& msg, std::uint64_t seq, std::uint64_t k) {
  msg.seq(seq);
  msg.stamp_s(static_cast<double>(k) * 1e-3);
  msg.law("pivs");
  msg.base_x_m(1e-3 * std::sin(k * 0.02));
  msg.det_jjt(1e-3 + 1e-4 * std::cos(k * 1e-3));
}

// What one flooded topic sent and what the file holds of it.
struct Stream {
  explicit Stream(std::string name) : topic(std::move(name)) {}
  std::string topic;
  std::uint64_t sent = 0, warmup_sent = 0;
  std::set<std::uint64_t> recorded;
  std::uint64_t warmup_recorded = 0;
};

// A typed writer behind a type-free face; it must go before the participant does.
struct StreamWriter {
  std::function<bool(std::uint64_t seq, std::uint64_t k)> write;
  std::function<bool(std::chrono::milliseconds)> wait_for_acknowledgments;
};

template <typename T, typename PubSub>
StreamWriter make_writer(trep::dds::Participant& participant, const char* topic) {
  auto writer = std::make_shared<trep::dds::Writer<T, PubSub>>(participant, topic, trep::dds::kStreamWriterProfile);
  auto msg = std::make_shared<T>();
  if (!writer->wait_for_readers(1, std::chrono::seconds(20)))
    throw std::runtime_error(fmt::format("the logger did not match {}", topic));
  return {[writer, msg](std::uint64_t seq, std::uint64_t k) {
            fill(*msg, seq, k);
            return writer->write(*msg);
          },
          [writer](std::chrono::milliseconds t) { return writer->wait_for_acknowledgments(t); }};
}

// Where the missing sequence numbers are: the first few gaps as [first, last] ranges.
void print_gaps(const std::set<std::uint64_t>& seqs, std::uint64_t sent) {
  std::uint64_t expected = 0, gaps = 0;
  auto report = [&](std::uint64_t first, std::uint64_t last) {
    if (++gaps <= 8) std::printf("    missing     [%llu, %llu]\n", static_cast<unsigned long long>(first), static_cast<unsigned long long>(last));
  };
  for (std::uint64_t s : seqs) {
    if (s >= sent) break;
    if (s > expected) report(expected, s - 1);
    expected = s + 1;
  }
  if (expected < sent) report(expected, sent - 1);
  if (gaps > 8) std::printf("    ... %llu gaps in all\n", static_cast<unsigned long long>(gaps));
}

int run(double multiple, double duration_s, int domain, const std::string& compression, bool best_effort, bool mix,
        const std::string& json_file, const trep::CommonOptions& common) {
  const fs::path build_dir = fs::canonical("/proc/self/exe").parent_path().parent_path();
  const trep::TempDir tmp("trep_flood");
  const fs::path dir = tmp.path();
  const std::string file = (dir / "flood.mcap").string();
  trep::dds::DdsOptions dds = common.dds();
  dds.domain_id = domain;
  int status = 0;
  std::uint64_t sent = 0;
  double wall_s = 0;
  std::vector<Stream> streams;
  {
    std::vector<std::string> argv{(build_dir / "logger/trep_logger").string(), "--out", file, "--domain",
                                  std::to_string(domain), "--qos", dds.qos_file, "--compression", compression};
    if (best_effort) argv.push_back("--best-effort");
    trep::ChildProcess logger("trep_logger", argv, {{"TREP_DOMAIN", std::to_string(domain)}},
                              (dir / "logger.out").string(), (dir / "logger.err").string());
    trep::dds::Participant participant("trep_flood", dds);
    std::vector<StreamWriter> writers;
    streams.emplace_back(trep::dds::kPlantStateTopic);
    writers.push_back(make_writer<trep::PlantState, trep::PlantStatePubSubType>(participant, trep::dds::kPlantStateTopic));
    if (mix) {
      streams.emplace_back(trep::dds::kCommandTopic);
      writers.push_back(make_writer<trep::JointCommand, trep::JointCommandPubSubType>(participant, trep::dds::kCommandTopic));
      streams.emplace_back(trep::dds::kDiagnosticsTopic);
      writers.push_back(make_writer<trep::ControllerDiagnostics, trep::ControllerDiagnosticsPubSubType>(
          participant, trep::dds::kDiagnosticsTopic));
    }
    // The writer matching the reader does not mean the reader has matched the writer yet: a flood
    // sent into that gap is lost (best-effort) or repaired by the thousand (reliable). Warm up at
    // the scenario's 1 kHz until a reliable recorder acknowledges, or for 0.5 s (best-effort).
    for (std::size_t i = 0; i < streams.size(); ++i) {
      Stream& s = streams[i];
      const auto warmup_end = Clock::now() + std::chrono::seconds(best_effort ? 0 : 10) + std::chrono::milliseconds(500);
      for (bool acknowledged = false; !acknowledged && Clock::now() < warmup_end; ++s.warmup_sent) {
        if (!writers[i].write(kWarmupSeq + s.warmup_sent, s.warmup_sent)) throw std::runtime_error("warm-up write failed");
        acknowledged = !best_effort && writers[i].wait_for_acknowledgments(std::chrono::milliseconds(1));
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    const double rate = kScenarioRate_msg_s * multiple;
    const auto total = static_cast<std::uint64_t>(rate * duration_s);
    const auto period = std::chrono::duration<double>(1.0 / rate);
    const auto start = Clock::now();
    for (; sent < total && !trep::Shutdown::requested(); ++sent) {
      // Paced in bursts of 100 so the pacing costs little.
      if (sent % 100 == 0)
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(sent)));
      const std::size_t i = sent % streams.size();  // state, command, diagnostics in turn, as in a period
      if (!writers[i].write(streams[i].sent, sent))
        throw std::runtime_error(fmt::format("write {} on {} failed", streams[i].sent, streams[i].topic));
      ++streams[i].sent;
    }
    wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    for (StreamWriter& w : writers) w.wait_for_acknowledgments(std::chrono::seconds(10));
    // A best-effort reader acknowledges nothing: give it time to take what is still queued.
    if (best_effort) std::this_thread::sleep_for(std::chrono::milliseconds(500));
    status = logger.stop(std::chrono::seconds(10));
  }
  std::uint64_t payload_bytes = 0;
  trep::mcap::FileInfo info;
  if (fs::exists(file)) {
    info = trep::mcap::read_file(file, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
      const auto s = std::find_if(streams.begin(), streams.end(), [&](const Stream& x) { return x.topic == c.topic; });
      if (s == streams.end() || m.data.size() < 12) return;
      std::uint64_t seq = 0;
      std::memcpy(&seq, m.data.data() + 4, sizeof seq);  // `seq` is every type's first member, after the encapsulation
      if (seq >= kWarmupSeq)
        ++s->warmup_recorded;
      else
        s->recorded.insert(seq);
      payload_bytes += m.data.size();
    });
  }
  const std::uint64_t file_bytes = fs::exists(file) ? fs::file_size(file) : 0;
  if (status != 0) throw std::runtime_error(fmt::format("trep_logger ended with {}", trep::ChildProcess::describe(status)));
  std::printf("\nrecorder flood: %.0fx the scenario's %.0f msg/s on %s, %s recorder, %s chunks, domain %d\n", multiple,
              kScenarioRate_msg_s, mix ? "state, command and diagnostics" : "the state topic",
              best_effort ? "best-effort" : "reliable", compression.c_str(), domain);
  std::printf("  sent          %10llu messages in %.3f s = %.0f msg/s (target %.0f)\n",
              static_cast<unsigned long long>(sent), wall_s, sent / wall_s, kScenarioRate_msg_s * multiple);
  std::uint64_t drops = 0;
  for (const Stream& s : streams) {
    drops += s.sent - s.recorded.size();
    std::printf("  %-30s warm-up %llu sent, %llu recorded; flood %llu sent, %zu recorded, %llu dropped\n", s.topic.c_str(),
                static_cast<unsigned long long>(s.warmup_sent), static_cast<unsigned long long>(s.warmup_recorded),
                static_cast<unsigned long long>(s.sent), s.recorded.size(),
                static_cast<unsigned long long>(s.sent - s.recorded.size()));
    print_gaps(s.recorded, s.sent);
  }
  std::printf("  drops         %10llu\n", static_cast<unsigned long long>(drops));
  std::printf("  file          %10llu bytes for %llu payload bytes: compression ratio %.2f; %llu messages, complete %s\n",
              static_cast<unsigned long long>(file_bytes), static_cast<unsigned long long>(payload_bytes),
              file_bytes ? static_cast<double>(payload_bytes) / file_bytes : 0.0,
              static_cast<unsigned long long>(info.messages), info.complete ? "yes" : "NO");
  if (!json_file.empty()) {
    std::ofstream json(json_file);
    json << fmt::format(
        "{{\"recorder\": \"{}\", \"mix\": {}, \"requested_msg_s\": {:.9g}, \"sent\": {}, \"wall_s\": {:.9g}, "
        "\"sent_msg_s\": {:.9g}, \"recorded\": {}, \"drops\": {}, \"file_bytes\": {}, \"complete\": {}}}\n",
        best_effort ? "best_effort" : "reliable", mix, kScenarioRate_msg_s * multiple, sent, wall_s, sent / wall_s,
        sent - drops, drops, file_bytes, info.complete);
    if (!json) throw std::runtime_error("cannot write " + json_file);
  }
  std::ifstream logger_out(dir / "logger.out");
  for (std::string line; std::getline(logger_out, line);) std::printf("  | %s\n", line.c_str());
  if (const auto leftovers = trep::shm_port_files(domain); !leftovers.empty())
    std::printf("  warning: %zu Fast DDS port file(s) of domain %d left in /dev/shm (e.g. %s)\n", leftovers.size(), domain,
                leftovers.front().c_str());
  return drops == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"Floods a real trep_logger with PlantState samples and reports messages/s, drops, file size"};
  trep::CommonOptions common;
  trep::add_common_options(app, common);
  double multiple = 50, duration_s = 5;
  int domain = 160;
  std::string compression = "zstd";
  app.add_option("--multiple", multiple, "rate as a multiple of the scenario's 3000 msg/s (default 50)")
      ->check(CLI::PositiveNumber);
  app.add_option("--seconds", duration_s, "flood duration (default 5)")->check(CLI::PositiveNumber);
  app.add_option("--flood-domain", domain, "private DDS domain (default 160)")->check(CLI::Range(0, 232));
  app.add_option("--compression", compression, "zstd, lz4 or none")->check(CLI::IsMember({"zstd", "lz4", "none"}));
  bool best_effort = false;
  app.add_flag("--best-effort", best_effort, "run the recorder with --best-effort (default: reliable, as in lockstep)");
  bool mix = false;
  app.add_flag("--mix", mix, "flood state, command and diagnostics in turn, the scenario's mix (default: the state only)");
  std::string json_file;
  app.add_option("--json", json_file, "also write the figures to this JSON file");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_logger_flood_bench")) return *code;
  return trep::run_main("trep_logger_flood_bench", common,
                        [&] { return run(multiple, duration_s, domain, compression, best_effort, mix, json_file, common); });
}
