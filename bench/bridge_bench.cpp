// trep_bridge_bench: the hardware bridge's real-time loop against the emulated robot at 1 kHz, for
// a long run, beside cyclictest (Debian rt-tests) in the same run as the machine's own timer floor.
// Prints, per scheduling (SCHED_FIFO, then normal): the bridge's period jitter p50/p99/max (from
// trep/bridge/status), its sensor-in to command-out latency, the late fraction (from the plant's
// states), and cyclictest's latency p50/p99/max; target: bridge p99 jitter <= 2x cyclictest's p99.
#include <fmt/format.h>
#include <trepPubSubTypes.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "trep/components/app.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/process.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/temp_dir.hpp"
#include "circle_plan.hpp"
#include "cyclictest.hpp"

namespace {

using nlohmann::json;

using trep::bench::Percentiles;

// The newest trep/bridge/status of the run (latched: the final one arrives even after the bridge is
// gone) and the plant's late count, read best-effort so that the bench never holds the bridge.
class StatusWatcher {
 public:
  StatusWatcher(int domain, const std::string& graph)
      : participant_("trep_bridge_bench", trep::dds::DdsOptions{domain, trep::dds::default_qos_file(), graph}),
        reader_(participant_, trep::dds::kBridgeStatusTopic, trep::dds::kLatchedReaderProfile,
                [this](const trep::BridgeStatus& s, const auto&) {
                  std::lock_guard<std::mutex> lock(mutex_);
                  if (!last_ || s.periods() >= last_->periods()) last_ = s;
                }),
        states_(participant_, trep::dds::kPlantStateTopic, trep::dds::kStreamBestEffortReaderProfile,
                [this](const trep::PlantState& s, const auto&) {
                  std::lock_guard<std::mutex> lock(mutex_);
                  late_ = std::max<std::uint64_t>(late_, s.late_commands());
                }) {}
  std::optional<trep::BridgeStatus> last() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_;
  }
  std::uint64_t late() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return late_;
  }

 private:
  mutable std::mutex mutex_;
  std::optional<trep::BridgeStatus> last_;
  std::uint64_t late_ = 0;
  trep::dds::Participant participant_;
  trep::dds::Reader<trep::BridgeStatus, trep::BridgeStatusPubSubType> reader_;
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> states_;
};

struct Result {
  std::string scheduling;
  bool ok = false;
  std::string error;
  Percentiles jitter_us, latency_us, cyclictest_us;
  std::uint64_t periods = 0, late_periods = 0, skipped = 0, lost = 0, robot_watchdog_trips = 0;
  std::string final_state;
  double late_fraction = 0;
  bool target_met = false;
};

Result run_once(const std::string& bin_dir, int domain, double duration_s, int rt_priority) {
  Result r;
  r.scheduling = rt_priority > 0 ? fmt::format("SCHED_FIFO {}", rt_priority) : "normal";
  trep::TempDir dir("trep_bridge_bench");
  const trep::bench::CirclePlan plan = trep::bench::circle_plan(duration_s);
  std::ofstream(dir.file("plan.yaml")) << plan.yaml;
  std::ofstream(dir.file("deploy.yaml")) << fmt::format(
      "model: model/trep_r.yaml\nqos: deploy/qos.xml\nclock: realtime\nrt_priority: {}\nplant: hw\n"
      "hw: {{emulator: true}}\noutput_dir: {}\ntrajectory: {{plan: {}}}\nlogger: {{enabled: false}}\nplots: false\n"
      "run_timeout_s: {}\nruns:\n  - law: pivs_velocity\n    allow_safe_stop: true\n",
      rt_priority, dir.path(), dir.file("plan.yaml"), duration_s * 3 + 60);

  // The launcher's graph is its own (a DDS partition): the watcher joins it by name.
  const std::string graph = fmt::format("bridge-bench-{}-{}", getpid(), rt_priority);
  StatusWatcher status(domain, graph);
  const long loops = static_cast<long>(duration_s * 1000);
  trep::ChildProcess cyclictest("cyclictest", trep::bench::cyclictest_argv(loops, dir.file("cyclictest.txt")), {},
                                dir.file("cyclictest.out"), dir.file("cyclictest.err"));
  trep::ChildProcess launch("trep_launch",
                            {bin_dir + "/deploy/trep_launch", "--config", dir.file("deploy.yaml"), "--bin-dir", bin_dir,
                             "--domain", std::to_string(domain), "--graph", graph},
                            {}, dir.file("launch.out"), dir.file("launch.err"));
  const auto launch_status = launch.wait_for(std::chrono::seconds(static_cast<long>(duration_s * 3 + 120)));
  const auto cyclic_status = cyclictest.wait_for(std::chrono::seconds(static_cast<long>(duration_s + 60)));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the latched final status
  if (!launch_status || *launch_status != 0) {
    std::ifstream err(dir.file("launch.err"));
    std::stringstream ss;
    ss << err.rdbuf();
    const std::string text = ss.str();
    r.error = "the run failed: " + text.substr(text.size() > 600 ? text.size() - 600 : 0);
    return r;
  }
  const std::optional<Percentiles> cyclic = cyclic_status ? trep::bench::read_cyclictest_histogram(dir.file("cyclictest.txt"))
                                                          : std::nullopt;
  const std::optional<trep::BridgeStatus> s = status.last();
  if (!cyclic || !s) {
    r.error = !cyclic ? "no cyclictest histogram (is rt-tests installed, and may it use SCHED_FIFO?)"
                      : "no trep/bridge/status received";
    return r;
  }
  r.cyclictest_us = *cyclic;
  r.jitter_us = {s->jitter_p50_us(), s->jitter_p99_us(), s->jitter_max_us()};
  r.latency_us = {s->latency_p50_us(), s->latency_p99_us(), s->latency_max_us()};
  r.periods = s->periods();
  r.skipped = s->packets_skipped();
  r.lost = s->packets_lost();
  r.robot_watchdog_trips = s->watchdog_trips();
  r.final_state = s->reason();
  r.late_periods = status.late();
  const double plan_periods = plan.duration_s * 1000;
  r.late_fraction = static_cast<double>(r.late_periods) / plan_periods;
  r.target_met = r.jitter_us.p99 <= 2 * r.cyclictest_us.p99;
  r.ok = true;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  trep::Shutdown::install();
  CLI::App app{"Bridge loop benchmark: trep_hw_bridge against trep_robot_emulator at 1 kHz beside cyclictest, "
               "with SCHED_FIFO and with normal scheduling"};
  double duration_s = 60;
  int domain = 40, rt_priority = 80;
  std::string json_file;
  std::string bin_dir = trep::source_path("build");
  app.add_option("--duration", duration_s, "seconds of each run (default 60)")->check(CLI::Range(3.0, 3600.0));
  app.add_option("--domain", domain, "DDS domain (default 40)")->check(CLI::Range(0, 232));
  app.add_option("--rt-priority", rt_priority, "SCHED_FIFO priority of the first run's bridge (default 80)")
      ->check(CLI::Range(2, 98));
  app.add_option("--bin-dir", bin_dir, "build tree with the programs (default: the repo's build/)");
  app.add_option("--json", json_file, "also write the figures to this JSON file");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_bridge_bench")) return *code;
  if (!std::isfinite(duration_s)) {
    std::fprintf(stderr, "trep_bridge_bench: error: --duration: expected a finite number\n");
    return 2;
  }
  json out = json::object();
  bool all_ok = true;
  std::printf("%-14s | %-26s | %-26s | %-10s | %-26s | target p99 <= 2x cyclictest\n", "scheduling",
              "bridge jitter p50/p99/max", "sensor->command p50/p99/max", "late", "cyclictest p50/p99/max");
  for (const int priority : {rt_priority, 0}) {
    if (trep::Shutdown::requested()) return 130;
    const Result r = run_once(bin_dir, domain, duration_s, priority);
    if (!r.ok) {
      std::printf("%-14s | error: %s\n", r.scheduling.c_str(), r.error.c_str());
      all_ok = false;
      continue;
    }
    std::printf("%-14s | %6.0f / %6.0f / %7.0f us | %6.0f / %6.0f / %7.0f us | %8.4f %% | %6.0f / %6.0f / %7.0f us | %s\n",
                r.scheduling.c_str(), r.jitter_us.p50, r.jitter_us.p99, r.jitter_us.max, r.latency_us.p50,
                r.latency_us.p99, r.latency_us.max, 100 * r.late_fraction, r.cyclictest_us.p50, r.cyclictest_us.p99,
                r.cyclictest_us.max, r.target_met ? "met" : "NOT met");
    std::printf("%-14s   %llu periods, %llu late, %llu skipped (behind), %llu lost, robot watchdog trips %llu; bridge: %s\n",
                "", static_cast<unsigned long long>(r.periods), static_cast<unsigned long long>(r.late_periods),
                static_cast<unsigned long long>(r.skipped), static_cast<unsigned long long>(r.lost),
                static_cast<unsigned long long>(r.robot_watchdog_trips), r.final_state.c_str());
    std::fflush(stdout);
    out[priority > 0 ? "sched_fifo" : "normal"] = {
        {"bridge_jitter_us", r.jitter_us.to_json()},   {"bridge_latency_us", r.latency_us.to_json()},
        {"cyclictest_us", r.cyclictest_us.to_json()},  {"late_fraction", r.late_fraction},
        {"periods", r.periods},                        {"skipped", r.skipped},
        {"robot_watchdog_trips", r.robot_watchdog_trips}, {"bridge_final_reason", r.final_state},
        {"target", "bridge jitter p99 <= 2 x cyclictest p99"}, {"target_met", r.target_met},
        {"duration_s", duration_s}};
  }
  if (!json_file.empty()) std::ofstream(json_file) << out.dump(2) << "\n";
  return all_ok ? 0 : 1;
}
