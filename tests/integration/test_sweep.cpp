// A sweep through the real launcher: its variants run side by side, each in a graph of its own (on
// a domain per job), and each reproduces its run alone bit for bit; a failing variant is named while
// the others finish; Ctrl-C stops them all; a bad sweep config ends with one line naming the key.
#include <gtest/gtest.h>

#include <signal.h>

#include <nlohmann/json.hpp>
#include <algorithm>
#include <set>
#include <thread>

#include "../support/programs.hpp"

using namespace trep::test_support;
using nlohmann::json;

namespace {

// Each sweep runs with --jobs 2 and so uses its domain and the next one (one per job).
constexpr int kDomainDeterminism = 170;
constexpr int kDomainFailure = 172;
constexpr int kDomainInterrupt = 174;
// Nothing starts there unless a bad config is wrongly accepted (its graph then says so).
constexpr int kDomainBadConfig = 170;
constexpr const char* kGraphBadConfig = "badsweep";

// The shared memory of a sweep's two domains, cleaned when the test ends.
struct SweepShmGuard {
  DomainShmGuard first, second;
  explicit SweepShmGuard(int domain) : first{domain}, second{domain + 1} {}
};

bool nothing_left_on(int domain) {
  for (int d : {domain, domain + 1})
    if (!processes_on_domain(d).empty() || !trep::shm_port_files(d).empty()) return false;
  return true;
}

std::string replace_once(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("no '" + from + "' to replace");
  return text.replace(at, from.size(), to);
}

// The repo's model with a shorter circle (1.5 s, then a `hold_s` hold) and a deploy config of it
// holding `body` (the sweep, or runs), written into `dir`; returns the config's path.
std::string write_config(const TempDir& dir, const std::string& body, const std::string& hold_s = "0.5") {
  std::string model = read_file(source("model/trep_r.yaml"));
  model = replace_once(model, "duration_s: 3.0 ", "duration_s: 1.5 ");
  model = replace_once(model, "hold_s: 1.0 ", "hold_s: " + hold_s + " ");
  write_file(dir.file("model.yaml"), model);
  write_file(dir.file("deploy.yaml"), "model: " + dir.file("model.yaml") + "\n" + body);
  return dir.file("deploy.yaml");
}

const std::string kTwoLawsTwoRadii = "sweep:\n  law: [pivs, pinv]\n  radius_m: [0.06, 0.07]\n";

json read_json(const std::string& path) { return json::parse(read_file(path)); }

int lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

std::size_t count_processes(int domain, const std::string& name) {
  std::size_t n = 0;
  for (pid_t p : processes_on_domain(domain)) {
    std::string comm = read_file("/proc/" + std::to_string(p) + "/comm");
    while (!comm.empty() && comm.back() == '\n') comm.pop_back();
    n += comm == name;
  }
  return n;
}

}  // namespace

// 2 laws x 2 radii with --jobs 2, then --jobs 1, then one variant as a plain launch: the same
// metrics, to the last bit, whichever graphs shared the domain with it.
TEST(SweepGraph, ParallelVariantsEqualTheirSoloRunsBitForBit) {
  const SweepShmGuard shm_guard{kDomainDeterminism};
  TempDir dir, parallel_out, sequential_out, solo_out;
  const std::string config = write_config(dir, kTwoLawsTwoRadii);
  const ProgramResult parallel =
      run_program(launcher_argv(parallel_out.path(), kDomainDeterminism, {"--jobs", "2"}, config), {}, std::chrono::seconds(300));
  ASSERT_EQ(parallel.status, 0) << parallel.out << parallel.err;
  const ProgramResult sequential =
      run_program(launcher_argv(sequential_out.path(), kDomainDeterminism, {"--jobs", "1"}, config), {}, std::chrono::seconds(300));
  ASSERT_EQ(sequential.status, 0) << sequential.out << sequential.err;
  // Plain progress lines (not a terminal): two graphs at once only with --jobs 2.
  EXPECT_NE(parallel.out.find("sweep: 0/4 done, 2 running\n"), std::string::npos) << parallel.out;
  EXPECT_NE(parallel.out.find("sweep: 4/4 done, 0 running\n"), std::string::npos) << parallel.out;
  EXPECT_EQ(sequential.out.find("2 running"), std::string::npos) << sequential.out;

  const json sweep = read_json(parallel_out.file("sweep.json"));
  EXPECT_EQ(sweep.at("sweep").at("jobs"), 2);
  EXPECT_EQ(sweep.at("sweep").at("completed"), 4);
  EXPECT_EQ(sweep.at("sweep").at("domains"), json::array({kDomainDeterminism, kDomainDeterminism + 1}));
  const json& variants = sweep.at("variants");
  ASSERT_EQ(variants.size(), 4u);
  std::set<int> domains_used;
  for (const json& v : variants) domains_used.insert(v.at("domain_id").get<int>());
  EXPECT_EQ(domains_used, (std::set<int>{kDomainDeterminism, kDomainDeterminism + 1}));
  const std::vector<std::pair<std::string, double>> expected = {{"pivs", 0.06}, {"pivs", 0.07}, {"pinv", 0.06}, {"pinv", 0.07}};
  const json all_metrics = read_json(parallel_out.file("metrics.json"));
  for (std::size_t k = 0; k < 4; ++k) {
    const std::string name = "v" + std::to_string(k);
    const json& v = variants[k];
    EXPECT_EQ(v.at("name"), name);
    EXPECT_EQ(v.at("law"), expected[k].first);
    EXPECT_EQ(v.at("radius_m").get<double>(), expected[k].second);
    EXPECT_EQ(v.at("result"), "ok") << v.dump();
    const std::string metrics_file = "/" + name + "/metrics.json";
    const std::string text = read_file(parallel_out.path() + metrics_file);
    ASSERT_FALSE(text.empty()) << metrics_file;
    EXPECT_EQ(text, read_file(sequential_out.path() + metrics_file)) << name << ": --jobs 2 and --jobs 1 differ";
    EXPECT_EQ(json::parse(text).at(expected[k].first), v.at("metrics")) << name;
    EXPECT_EQ(all_metrics.at(name), v.at("metrics")) << name;
    EXPECT_NE(read_file(parallel_out.path() + "/" + name + "/" + expected[k].first + ".mcap").size(), 0u) << name;
    // One summary row per variant.
    EXPECT_NE(parallel.out.find(name + "      " + expected[k].first), std::string::npos) << parallel.out;
  }
  // The variants differ from each other: a radius and a law change the run.
  EXPECT_NE(variants[0].at("metrics"), variants[1].at("metrics"));
  EXPECT_NE(variants[0].at("metrics"), variants[2].at("metrics"));

  TempDir solo_dir;
  const std::string solo_config = write_config(solo_dir, "runs: [{law: pinv}]\n");
  const ProgramResult solo = run_program(
      launcher_argv(solo_out.path(), kDomainDeterminism, {"--radius", "0.07", "--no-plots"}, solo_config), {},
      std::chrono::seconds(120));
  ASSERT_EQ(solo.status, 0) << solo.err;
  EXPECT_EQ(read_file(solo_out.file("metrics.json")), read_file(parallel_out.file("v3/metrics.json")))
      << "a variant differs from the same run alone";
  EXPECT_TRUE(nothing_left_on(kDomainDeterminism)) << "a clean sweep leaves no processes and no shared-memory ports";
}

// A variant whose controller is killed fails, named with its parameters; the others finish, and
// the exit code says that one failed.
TEST(SweepGraph, AFailingVariantIsNamedAndTheOthersFinish) {
  const SweepShmGuard shm_guard{kDomainFailure};
  TempDir dir, out;
  const std::string config = write_config(dir, kTwoLawsTwoRadii);
  trep::ChildProcess launch("trep_launch",
                            launcher_argv(out.path(), kDomainFailure, {"--jobs", "2", "--graph", "sweepfail"}, config), {},
                            out.file("stdout"), out.file("stderr"));
  const pid_t controller = wait_for_process_with_env("TREP_GRAPH=sweepfail-v1", "trep_controller");
  ASSERT_NE(controller, 0) << read_file(out.file("stderr"));
  kill(controller, SIGKILL);
  const auto status = launch.wait_for(std::chrono::seconds(120));
  ASSERT_TRUE(status.has_value()) << "the sweep did not end";
  const std::string err = read_file(out.file("stderr"));
  EXPECT_EQ(*status, 1) << err;
  EXPECT_NE(err.find("sweep: variant v1 (law pivs, radius_m 0.07) failed: run 'pivs': process 'controller' ended "
                     "unexpectedly (killed by signal 9"),
            std::string::npos)
      << err;
  const json sweep = read_json(out.file("sweep.json"));
  EXPECT_EQ(sweep.at("sweep").at("failed"), json::array({"v1"}));
  for (const char* name : {"v0", "v2", "v3"}) EXPECT_FALSE(read_file(out.path() + "/" + name + "/metrics.json").empty()) << name;
  const json& variants = sweep.at("variants");
  EXPECT_EQ(variants[1].at("result"), "failed");
  EXPECT_FALSE(variants[1].contains("metrics"));
  for (std::size_t k : {0u, 2u, 3u}) EXPECT_EQ(variants[k].at("result"), "ok") << variants[k].dump();
  EXPECT_TRUE(processes_on_domain(kDomainFailure).empty() && processes_on_domain(kDomainFailure + 1).empty())
      << "processes left running";
}

// Ctrl-C with two variants running: both graphs stop, the launcher exits 130 within bounded time,
// nothing is left on the domain, and sweep.json says which variants never ran.
TEST(SweepGraph, CtrlCStopsEveryRunningVariant) {
  const SweepShmGuard shm_guard{kDomainInterrupt};
  TempDir dir, out;
  const std::string config = write_config(dir, kTwoLawsTwoRadii, "60");
  trep::ChildProcess launch("trep_launch", launcher_argv(out.path(), kDomainInterrupt, {"--jobs", "2"}, config), {},
                            out.file("stdout"), out.file("stderr"));
  const auto plants = [] {
    return count_processes(kDomainInterrupt, "trep_plant_sim") + count_processes(kDomainInterrupt + 1, "trep_plant_sim");
  };
  for (int i = 0; i < 1200 && plants() < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  ASSERT_EQ(plants(), 2u) << read_file(out.file("stderr"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto t0 = std::chrono::steady_clock::now();
  launch.send_signal(SIGINT);
  const auto status = launch.wait_for(std::chrono::seconds(20));
  // What each running variant's launcher said, for a slow or unclean stop.
  const auto variant_logs = [&] {
    std::string text = read_file(out.file("stderr"));
    for (const char* v : {"v0", "v1"}) text += std::string("\n--- ") + v + "/launcher.log:\n" + read_file(out.file(std::string(v) + "/launcher.log"));
    return text;
  };
  ASSERT_TRUE(status.has_value()) << "the sweep did not stop\n" << variant_logs();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10)) << variant_logs();
  EXPECT_EQ(*status, 130) << variant_logs();
  EXPECT_TRUE(nothing_left_on(kDomainInterrupt)) << "a clean stop leaves no processes and no shared-memory ports";
  const json sweep = read_json(out.file("sweep.json"));
  EXPECT_EQ(sweep.at("sweep").at("interrupted"), true);
  const json& variants = sweep.at("variants");
  EXPECT_EQ(variants[0].at("result"), "interrupted");
  EXPECT_EQ(variants[1].at("result"), "interrupted");
  EXPECT_EQ(variants[2].at("result"), "not run");
  EXPECT_EQ(variants[3].at("result"), "not run");
}

// Every bad sweep: exit 2 and one line naming the key (or flag), before any DDS starts.
TEST(SweepGraph, BadSweepConfigsEndWithOneLineNamingTheKey) {
  TempDir dir;
  write_file(dir.file("friction.yaml"), "viscous_n_m_s_rad: [0.1, 0.05, 0.01]\n");
  write_file(dir.file("plan.yaml"), "name: hold\nsegments:\n  - hold: {duration_s: 1}\n");
  const std::string friction = "  friction: " + dir.file("friction.yaml") + "\n";
  const std::vector<std::tuple<std::string, std::vector<std::string>, std::string>> cases = {
      {"sweep:\n  law: []\n", {}, "sweep.law: expected a non-empty list"},
      {"sweep:\n  radius_m: [0.06]\n", {}, "sweep.law: missing key"},
      {"sweep:\n  law: [pivs, pinv, pivs]\n", {}, "sweep.law[2]: listed twice"},
      {"sweep:\n  law: [pivs, foo]\n", {}, "sweep.law[1]: unknown control law 'foo'"},
      {"sweep:\n  law: [pivs]\n  radius_m: [0.06, .nan]\n", {}, "sweep.radius_m[1]: expected a finite number"},
      {"sweep:\n  law: [pivs]\n  radius_m: [0.06, 0.06]\n", {}, "sweep.radius_m[1]: listed twice"},
      {"sweep:\n  law: [pivs]\n  radius_m: [0.06, 0.9]\n", {}, "sweep.radius_m[1]: must be in [0.001, 0.5], got 0.9"},
      {"sweep:\n  law: [pivs]\n  radius_m: [0.4]\n", {}, "sweep.radius_m[0]: a circle of radius 0.4 m"},
      {"sweep:\n  law: [pivs]\n  radius_m: 0.06\n", {}, "sweep.radius_m: expected a non-empty list"},
      {"sweep:\n  law: [pivs_sr]\n  friction_scale: [0.5]\n", {}, "sweep.friction_scale: scales sweep.friction, which is not given"},
      {"sweep:\n  law: [pivs_sr]\n  friction_scale: [0.5, 0]\n" + friction, {}, "sweep.friction_scale[1]: must be in (0, 10], got 0"},
      {"sweep:\n  law: [pivs_sr]\n  friction_scale: [1, 1.0]\n" + friction, {}, "sweep.friction_scale[1]: listed twice"},
      {"sweep:\n  law: [pivs]\n" + friction, {}, "sweep.friction: no law of sweep.law feeds forward a friction model"},
      {"sweep:\n  law: [pivs_sr]\n  friction: identified\n", {}, "sweep.friction: a sweep has no run to identify it from"},
      {"sweep:\n  law: [pivs]\n  radii: [0.06]\n", {}, "sweep.radii: unknown key"},
      {"sweep:\n  law: [pivs]\nruns: [{law: pinv}]\n", {}, "sweep: takes the place of runs"},
      {"clock: realtime\nsweep:\n  law: [pivs]\n", {}, "sweep: variants run lockstep"},
      {"trajectory: {plan: " + dir.file("plan.yaml") + "}\nsweep:\n  law: [pivs]\n  radius_m: [0.06]\n", {},
       "sweep.radius_m: varies the circle, but trajectory.plan replaces it"},
      {kTwoLawsTwoRadii, {"--jobs", "0"}, "--jobs: expected an integer in 1..256, got 0"},
      {kTwoLawsTwoRadii, {"--law", "pivs"}, "--law: the sweep's variants take their laws from sweep.law"},
      {kTwoLawsTwoRadii, {"--radius", "0.065"}, "--radius: the sweep's variants take their radii from sweep.radius_m"},
      {kTwoLawsTwoRadii, {"--clock", "realtime"}, "--clock: a sweep's variants run lockstep"},
      {kTwoLawsTwoRadii, {"--graph", std::string(62, 'g')}, "graph: the sweep's variant graph id"},
      {"runs: [{law: pivs}]\n", {"--jobs", "2"}, "--jobs: only a sweep's variants run in parallel"},
  };
  for (const auto& [body, flags, needle] : cases) {
    TempDir out;
    std::vector<std::string> argv = launcher_argv(out.path(), kDomainBadConfig, flags, write_config(dir, body));
    if (std::find(flags.begin(), flags.end(), "--graph") == flags.end()) argv.insert(argv.end(), {"--graph", kGraphBadConfig});
    const ProgramResult r = run_program(argv, {}, std::chrono::seconds(20));
    EXPECT_EQ(r.status, 2) << body << r.err;
    EXPECT_EQ(lines(r.err), 1) << body << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << body << r.err;
  }
  // A domain per job: two jobs from the last domain would need one past it.
  TempDir out;
  const ProgramResult r = run_program({binary("deploy/trep_launch"), "--config", write_config(dir, kTwoLawsTwoRadii), "--bin-dir",
                                       binary(""), "--out", out.path(), "--domain", "232", "--jobs", "2", "--graph",
                                       kGraphBadConfig},
                                      {}, std::chrono::seconds(20));
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--jobs: 2 variants at a time use the domains 232..233, beyond 232"), std::string::npos) << r.err;
  // The domain may be another test's meanwhile: what would have started is the bad configs' graph.
  for (int k = 0; k < 4; ++k)
    EXPECT_TRUE(processes_of_graph(std::string(kGraphBadConfig) + "-v" + std::to_string(k)).empty()) << "a bad sweep started";
}
