// The best-effort lockstep loop on real DDS (domains 218-221): the plant loses samples on
// purpose, resends by seq, and every law still reproduces the reliable graph bit for bit; the log
// holds every period once.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <future>
#include <map>
#include <regex>
#include <set>

#include "../support/programs.hpp"
#include "trep/components/realtime.hpp"
#include "trep/logger/mcap.hpp"
#include "trep/logger/recorder.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainReliable = 218;
constexpr int kDomainLossy = 219;
constexpr int kDomainBadInput = 220;
constexpr int kDomainOneCore = 221;

constexpr int kLoseEvery = 97;

// Without the scene: these runs compare the loop, and the scene's process only adds load.
std::string write_config(const TempDir& dir, const std::string& name, const std::string& body) {
  return write_deploy_config(dir, "scene: {enabled: false}\n" + body, name);
}

ScenarioRun launch(const std::string& config, int domain, const std::string& out_dir) {
  const DomainShmGuard shm_guard{domain};
  return run_scenario(domain, {}, config, out_dir);
}

std::uint64_t seq_of(const trep::mcap::Message& m) {
  std::uint64_t seq = 0;
  if (m.data.size() >= 12) std::memcpy(&seq, m.data.data() + 4, sizeof seq);
  return seq;
}

}  // namespace

TEST(LockstepTransport, BestEffortLosingSamplesOnPurposeReproducesTheReliableGraphForEveryLaw) {
  TempDir dir("test_lockstep_transport");
  TempDir out_reliable("test_lockstep_reliable"), out_lossy("test_lockstep_lossy");
  const std::string reliable_config = write_config(dir, "reliable.yaml", kEveryLawRuns);
  const std::string lossy_config = write_config(
      dir, "lossy.yaml", std::string(kEveryLawRuns) + "lockstep: {transport: best_effort, lose_every: " + std::to_string(kLoseEvery) + "}\n");
  auto reliable_run = std::async(std::launch::async, [&] { return launch(reliable_config, kDomainReliable, out_reliable.path()); });
  const ScenarioRun lossy = launch(lossy_config, kDomainLossy, out_lossy.path());
  const ScenarioRun reliable = reliable_run.get();
  ASSERT_EQ(reliable.result.status, 0) << reliable.result.err;
  ASSERT_EQ(lossy.result.status, 0) << lossy.result.err;
  EXPECT_NE(lossy.result.err.find("lockstep (best_effort loop"), std::string::npos) << lossy.result.err;
  EXPECT_NE(reliable.result.err.find("lockstep (reliable loop"), std::string::npos) << reliable.result.err;

  // Every run lost states and answers, and the plant resent at least once per loss.
  const std::regex lost(R"(resent states (\d+); lost on purpose \(--lose-every 97\): (\d+) states, (\d+) answers)");
  int runs = 0;
  for (auto it = std::sregex_iterator(lossy.result.err.begin(), lossy.result.err.end(), lost); it != std::sregex_iterator(); ++it) {
    ++runs;
    const unsigned long resent = std::stoul((*it)[1]), states = std::stoul((*it)[2]), answers = std::stoul((*it)[3]);
    EXPECT_GT(states, 30u);
    EXPECT_GT(answers, 30u);
    EXPECT_GE(resent, states + answers);
  }
  EXPECT_EQ(runs, 6) << lossy.result.err;

  ASSERT_FALSE(reliable.metrics_text.empty());
  for (const char* law : {"pivs", "pinv", "pivs_velocity", "pinv_velocity", "scvs", "pivs_sr"})
    EXPECT_NE(lossy.metrics_text.find(std::string("\"") + law + "\""), std::string::npos) << law;
  EXPECT_EQ(lossy.metrics_text, reliable.metrics_text) << "a lossy best-effort loop must reproduce the reliable one bit for bit";

  // The log of a lossy run holds each period's state and command once, and says how many copies it left out.
  const trep::mcap::FileInfo info = trep::mcap::read_file(out_lossy.file("pivs.mcap"), [&](const auto&, const auto&) {});
  ASSERT_TRUE(info.complete) << info.error;
  std::map<std::uint16_t, std::string> topic_of;
  for (const trep::mcap::Channel& c : info.channels) topic_of[c.id] = c.topic;
  std::map<std::string, std::vector<std::uint64_t>> seqs;
  trep::mcap::read_file(out_lossy.file("pivs.mcap"), [&](const trep::mcap::Channel& c, const trep::mcap::Message& m) {
    if (c.topic == "trep/plant/state" || c.topic == "trep/controller/command") seqs[c.topic].push_back(seq_of(m));
  });
  for (const char* topic : {"trep/plant/state", "trep/controller/command"}) {
    const std::vector<std::uint64_t>& s = seqs[topic];
    ASSERT_EQ(s.size(), 4000u) << topic;
    for (std::size_t k = 0; k < s.size(); ++k) ASSERT_EQ(s[k], k) << topic << " at " << k;
  }
  std::map<std::string, std::string> resent;
  for (const auto& [name, entries] : info.metadata)
    if (name == trep::logger::kResentMetadata) resent = entries;
  ASSERT_TRUE(resent.count("trep/plant/state")) << "no " << trep::logger::kResentMetadata << " record";
  // A lost state's first copy was never written: only lost answers' states reach the log twice.
  EXPECT_GT(std::stoul(resent["trep/plant/state"]), 30u);
  EXPECT_GT(std::stoul(resent["trep/controller/command"]), 30u);
  EXPECT_EQ(resent["trep/controller/diagnostics"], "0") << "the controller steps its law once per period";
  EXPECT_TRUE(processes_on_domain(kDomainReliable).empty()) << "processes left running";
  EXPECT_TRUE(processes_on_domain(kDomainLossy).empty()) << "processes left running";
}

// "Cpus_allowed_list" of /proc/<pid>/status, e.g. "0" or "0-1"; "" once the process is gone.
std::string cpus_allowed(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("Cpus_allowed_list:", 0) == 0) return line.substr(line.find_first_not_of(" \t", 18));
  return "";
}

// The processes of a launch on kDomainOneCore while it runs: pid -> {comm, Cpus_allowed_list}.
using Seen = std::map<pid_t, std::pair<std::string, std::string>>;
Seen watch_while(std::future<ProgramResult>& run) {
  Seen seen;
  for (auto until = std::chrono::steady_clock::now() + 60s;
       std::chrono::steady_clock::now() < until && run.wait_for(20ms) != std::future_status::ready;)
    for (const pid_t pid : processes_on_domain(kDomainOneCore)) {
      const std::string cpus = cpus_allowed(pid);
      std::string comm = read_file("/proc/" + std::to_string(pid) + "/comm");
      if (!comm.empty() && comm.back() == '\n') comm.pop_back();
      if (!cpus.empty()) seen[pid] = {comm, cpus};
    }
  return seen;
}

TEST(LockstepTransport, CpusPinsEveryProcessOfTheLaunchAndTheRunStaysTheSame) {
  const std::vector<int> allowed = trep::allowed_cpus();
  const int first = allowed.front(), last = allowed.back();
  TempDir dir("test_lockstep_one_core");
  TempDir out_pinned("test_lockstep_pinned"), out_placed("test_lockstep_placed");
  const std::string runs = "runs:\n  - {law: pivs_velocity}\n";
  const std::string config = write_config(dir, "pivs.yaml", runs);
  auto launch_on = [&](const std::string& cfg, const std::string& out, const std::vector<std::string>& flags) {
    return std::async(std::launch::async, [&, cfg, out, flags] {
      const DomainShmGuard shm_guard{kDomainOneCore};
      return run_program(launcher_argv(out, kDomainOneCore, flags, cfg), {}, std::chrono::seconds(120));
    });
  };
  // The list form: every process of the graph (the launcher, which pinned itself first, has no
  // TREP_DOMAIN of its own to be found by) on one CPU.
  auto pinned = launch_on(config, out_pinned.path(), {"--cpus", std::to_string(last), "--lockstep-transport", "best_effort"});
  const Seen seen = watch_while(pinned);
  const ProgramResult r = pinned.get();
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("the launch runs on CPU " + std::to_string(last)), std::string::npos) << r.err;
  EXPECT_GE(seen.size(), 4u) << "logger, trajectory, controller, plant";
  for (const auto& [pid, process] : seen) EXPECT_EQ(process.second, std::to_string(last)) << process.first;

  // The map form: the logger's placement on one CPU, the loop's on another.
  const std::string placed_config = write_config(
      dir, "placed.yaml", runs + "cpus: {logger: [" + std::to_string(first) + "], trajectory: [" + std::to_string(last) +
                              "], controller: [" + std::to_string(last) + "], plant: [" + std::to_string(last) + "]}\n");
  auto placed = launch_on(placed_config, out_placed.path(), {});
  const Seen placed_seen = watch_while(placed);
  const ProgramResult p = placed.get();
  ASSERT_EQ(p.status, 0) << p.err;
  std::map<std::string, std::string> cpus_of;
  for (const auto& [pid, process] : placed_seen) cpus_of[process.first] = process.second;
  EXPECT_EQ(cpus_of["trep_logger"], std::to_string(first));
  EXPECT_EQ(cpus_of["trep_plant_sim"], std::to_string(last));
  EXPECT_EQ(cpus_of["trep_controller"], std::to_string(last));
  EXPECT_EQ(read_file(out_pinned.file("metrics.json")), read_file(out_placed.file("metrics.json")));
  EXPECT_TRUE(processes_on_domain(kDomainOneCore).empty()) << "processes left running";
}

TEST(LockstepTransport, BadKeysAndFlagsAreNamed) {
  TempDir dir("test_lockstep_transport_bad");
  TempDir out("test_lockstep_transport_bad_out");
  const DomainShmGuard shm_guard{kDomainBadInput};
  struct Case {
    std::string body, expected;
  };
  for (const Case& c : std::vector<Case>{
           {"lockstep: {transport: fast}\n", "lockstep.transport"},
           {"lockstep: {lose_every: 1}\n", "lockstep.lose_every"},
           {"lockstep: {resend_after_s: 0, lose_every: 10}\n", "would stall the run"},
           {"lockstep: {resend_after_s: .nan}\n", "lockstep.resend_after_s"},
           {"lockstep: {transport: best_effort, speed: 2}\n", "speed"},
           {"cpus: [1023]\nruns: [{law: pivs}]\n", "cpus: CPU 1023 is not one this process may run on"},
           {"cpus: [0, 0]\n", "CPU 0 is listed twice"},
           {"cpus: []\n", "cpus"},
           {"cpus: [-1]\n", "cpus"},
           {"cpus: {logger: [1023]}\nruns: [{law: pivs}]\n", "cpus.logger: CPU 1023 is not one this process may run on"},
           {"cpus: {gpu: [0]}\n", "gpu"},
           {"cpus: {plant: 0}\n", "cpus.plant"},
       }) {
    const ProgramResult r =
        run_program(launcher_argv(out.path(), kDomainBadInput, {}, write_config(dir, "bad.yaml", c.body)), {}, 30s);
    EXPECT_EQ(r.status, 2) << c.body << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.body << r.err;
  }
  const ProgramResult flag = run_program(
      launcher_argv(out.path(), kDomainBadInput, {"--lockstep-transport", "udp"}, source("deploy/scenario.yaml")), {}, 30s);
  EXPECT_EQ(flag.status, 2) << flag.err;
  EXPECT_NE(flag.err.find("--lockstep-transport"), std::string::npos) << flag.err;
  for (const char* bad : {"5000", "x", "1023", "0,0"}) {
    const ProgramResult cpus =
        run_program(launcher_argv(out.path(), kDomainBadInput, {"--cpus", bad}, source("deploy/scenario.yaml")), {}, 30s);
    EXPECT_EQ(cpus.status, 2) << bad << cpus.err;
    EXPECT_NE(cpus.err.find("--cpus"), std::string::npos) << bad << cpus.err;
  }

  const std::vector<std::string> dds = {"--model", source("model/trep_r.yaml"), "--qos", source("deploy/qos.xml"),
                                        "--domain", std::to_string(kDomainBadInput)};
  auto plant = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv = {binary("plant_sim/trep_plant_sim")};
    argv.insert(argv.end(), dds.begin(), dds.end());
    argv.insert(argv.end(), extra.begin(), extra.end());
    return run_program(argv, {}, 30s);
  };
  for (const auto& [extra, expected] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"--loop-transport", "best_effort", "--clock", "realtime"}, "lockstep only"},
           {{"--loop-transport", "carrier_pigeon"}, "known: reliable, best_effort"},
           {{"--lose-every", "5", "--clock", "realtime"}, "--lose-every: lockstep only"},
           {{"--resend-after", "-1"}, "--resend-after"},
           {{"--resend-after", "nan"}, "--resend-after"},
       }) {
    const ProgramResult r = plant(extra);
    EXPECT_EQ(r.status, 2) << extra.front() << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << extra.front() << " " << r.err;
  }
  std::vector<std::string> controller = {binary("controller/trep_controller"), "--loop-transport", "reliably"};
  controller.insert(controller.end(), dds.begin(), dds.end());
  const ProgramResult r = run_program(controller, {}, 30s);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("--loop-transport: unknown lockstep transport 'reliably'"), std::string::npos) << r.err;
}
