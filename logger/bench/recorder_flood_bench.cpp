// trep_logger_flood_bench: floods a real trep_logger process with PlantState samples at a multiple
// of the scenario's message rate and reports what it recorded: messages/s, drops, file size and
// compression ratio. A benchmark (prints figures), not a test.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <trepPubSubTypes.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>
#include <thread>

#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/temp_dir.hpp"
#include "trep/logger/mcap.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The scenario publishes state, command and diagnostics once per 1 ms period.
constexpr double kScenarioRate_msg_s = 3000.0;

int run(double multiple, double duration_s, int domain, const std::string& compression, const trep::CommonOptions& common) {
  const fs::path build_dir = fs::canonical("/proc/self/exe").parent_path().parent_path();
  const trep::TempDir tmp("trep_flood");
  const fs::path dir = tmp.path();
  const std::string file = (dir / "flood.mcap").string();
  trep::dds::DdsOptions dds = common.dds();
  dds.domain_id = domain;
  int status = 0;
  std::uint64_t sent = 0;
  double wall_s = 0;
  {
    trep::ChildProcess logger("trep_logger",
                              {(build_dir / "logger/trep_logger").string(), "--out", file, "--domain",
                               std::to_string(domain), "--qos", dds.qos_file, "--compression", compression},
                              {{"TREP_DOMAIN", std::to_string(domain)}}, (dir / "logger.out").string(),
                              (dir / "logger.err").string());
    trep::dds::Participant participant("trep_flood", dds);
    trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType> writer(participant, trep::dds::kPlantStateTopic,
                                                                          trep::dds::kStreamWriterProfile);
    if (!writer.wait_for_readers(1, std::chrono::seconds(20))) throw std::runtime_error("the logger did not match");
    const double rate = kScenarioRate_msg_s * multiple;
    const auto total = static_cast<std::uint64_t>(rate * duration_s);
    const auto period = std::chrono::duration<double>(1.0 / rate);
    trep::PlantState msg;
    const auto start = Clock::now();
    for (; sent < total && !trep::Shutdown::requested(); ++sent) {
      // Paced in bursts of 100 so the pacing costs little.
      if (sent % 100 == 0)
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(sent)));
      msg.seq(sent);
      msg.stamp_s(static_cast<double>(sent) * 1e-3);
      msg.q({std::sin(sent * 1e-3), std::cos(sent * 1e-3), 0.5});
      msg.base_x_m(1e-3 * std::sin(sent * 0.02));
      if (!writer.write(msg)) throw std::runtime_error(fmt::format("write {} failed", sent));
    }
    wall_s = std::chrono::duration<double>(Clock::now() - start).count();
    writer.wait_for_acknowledgments(std::chrono::seconds(10));
    status = logger.stop(std::chrono::seconds(10));
  }
  std::set<std::uint64_t> seqs;
  std::uint64_t payload_bytes = 0;
  trep::mcap::FileInfo info;
  if (fs::exists(file)) {
    info = trep::mcap::read_file(file, [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
      if (c.topic != trep::dds::kPlantStateTopic || m.data.size() < 12) return;
      std::uint64_t seq = 0;
      std::memcpy(&seq, m.data.data() + 4, sizeof seq);  // first member after the encapsulation header
      seqs.insert(seq);
      payload_bytes += m.data.size();
    });
  }
  const std::uint64_t file_bytes = fs::exists(file) ? fs::file_size(file) : 0;
  if (status != 0) throw std::runtime_error(fmt::format("trep_logger ended with {}", trep::ChildProcess::describe(status)));
  std::printf("\nrecorder flood: %.0fx the scenario's %.0f msg/s, %s chunks, domain %d\n", multiple, kScenarioRate_msg_s,
              compression.c_str(), domain);
  std::printf("  sent          %10llu messages in %.3f s = %.0f msg/s (target %.0f)\n",
              static_cast<unsigned long long>(sent), wall_s, sent / wall_s, kScenarioRate_msg_s * multiple);
  std::printf("  recorded      %10zu distinct, %llu in the file, complete %s\n", seqs.size(),
              static_cast<unsigned long long>(info.messages), info.complete ? "yes" : "NO");
  std::printf("  drops         %10llu\n", static_cast<unsigned long long>(sent - seqs.size()));
  std::printf("  file          %10llu bytes for %llu payload bytes: compression ratio %.2f\n",
              static_cast<unsigned long long>(file_bytes), static_cast<unsigned long long>(payload_bytes),
              file_bytes ? static_cast<double>(payload_bytes) / file_bytes : 0.0);
  return seqs.size() == sent ? 0 : 1;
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
  CLI11_PARSE(app, argc, argv);
  return trep::run_main("trep_logger_flood_bench", common,
                        [&] { return run(multiple, duration_s, domain, compression, common); });
}
