// trep_live_view, the Foxglove WebSocket server: bad flags and keys, a port in use, a clean stop
// with a client connected, and a launched graph (--live-view) read by Foxglove's own Node client
// (@foxglove/ws-protocol, decoded with @foxglove/omgidl-serialization from the advertised schema):
// every sample equal to what the logger recorded for the same seq, the real-time stream at 1 kHz
// within 10 % and whole, every lockstep sample forwarded while another client comes and goes.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "../../support/one_line_error.hpp"
#include "../../support/programs.hpp"

using namespace trep::test_support;
using nlohmann::json;
using trep::ChildProcess;

namespace {

constexpr int kDomainFlags = 190;
constexpr int kDomainAlone = 191;
constexpr int kDomainRealtime = 192;
constexpr int kDomainLockstep = 193;
// TCP ports of these tests: a port per test, so that a socket in TIME_WAIT never meets the next.
constexpr int kPortBusy = 18791;
constexpr int kPortAlone = 18792;
constexpr int kPortRealtime = 18793;
constexpr int kPortLockstep = 18794;

std::vector<std::string> live_view_argv(int domain, const std::vector<std::string>& flags) {
  return program_argv("tools/live_view/trep_live_view", domain, flags);
}

std::vector<std::string> client_argv(int port, std::vector<std::string> flags) {
  std::vector<std::string> argv = {"/usr/bin/env", "node", source("tests/tools/live_view/live_view_client.mjs"), "--url",
                                   "ws://127.0.0.1:" + std::to_string(port)};
  argv.insert(argv.end(), flags.begin(), flags.end());
  return argv;
}

// The scenario's pivs run with the live view on `port`. A safe stop is a result: a VM stall of ten
// periods trips a real-time run's watchdog, and the plant publishes its 1 kHz states to the end either way.
std::string write_live_view_config(const TempDir& dir, int port) {
  const std::string path = dir.file("live_view.yaml");
  write_file(path, "trajectory:\n  radius_m: 0.07\nruns:\n  - {law: pivs, allow_safe_stop: true}\nplots: false\n"
                   "live_view:\n  port: " + std::to_string(port) + "\n");
  return path;
}

// A TCP listener on 127.0.0.1:port held for the test's duration.
struct BusyPort {
  explicit BusyPort(int port) : fd(socket(AF_INET, SOCK_STREAM, 0)) {
    const int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    listening = bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0 && listen(fd, 1) == 0;
  }
  ~BusyPort() { close(fd); }
  int fd;
  bool listening = false;
};

// A launched graph (--live-view) and Foxglove's client subscribed to trep/plant/state throughout.
struct LiveRun {
  json client;                       // live_view_client.mjs's summary
  Csv log_states;                    // trep-log export of the run's own log
  std::string launcher_err;
};

LiveRun run_graph_with_client(int domain, int port, const std::string& clock, bool second_client_leaves_early) {
  TempDir dir;
  BackgroundLaunch launch(domain, {"--clock", clock, "--live-view"},
                          write_live_view_config(dir, port));
  // A second viewer that connects, subscribes to everything and disconnects mid-run.
  std::optional<ChildProcess> brief;
  if (second_client_leaves_early)
    brief.emplace("brief_client", client_argv(port, {"--all", "--duration", "1", "--connect-timeout", "60"}),
                  ChildProcess::Env{}, dir.file("brief.out"), dir.file("brief.err"));
  const ProgramResult node =
      run_program(client_argv(port, {"--topics", "trep/plant/state", "--keep", "trep/plant/state", "--out",
                                     dir.file("client.json"), "--connect-timeout", "60"}),
                  {}, std::chrono::seconds(240));
  const std::optional<int> status = launch.launcher.wait_for(std::chrono::seconds(120));
  LiveRun run;
  run.launcher_err = launch.err();
  EXPECT_TRUE(status.has_value() && *status == 0) << run.launcher_err;
  EXPECT_EQ(node.status, 0) << node.err;
  if (brief) {
    const std::optional<int> brief_status = brief->wait_for(std::chrono::seconds(30));
    EXPECT_TRUE(brief_status.has_value() && *brief_status == 0) << read_file(dir.file("brief.err"));
  }
  if (node.status == 0) run.client = json::parse(read_file(dir.file("client.json")));
  const ProgramResult csv =
      run_program({binary("tools/trep_log/trep-log"), "export", launch.out.file("pivs.mcap"), "--topic", "trep/plant/state"});
  EXPECT_EQ(csv.status, 0) << csv.err;
  run.log_states = parse_csv(csv.out);
  return run;
}

// Every forwarded state, decoded by Foxglove's deserializer, equals the logged one of its seq.
void expect_samples_equal_the_log(const LiveRun& run) {
  const json& samples = run.client.at("samples").at("trep/plant/state");
  std::map<long, std::size_t> row_of_seq;
  for (std::size_t r = 0; r < run.log_states.rows.size(); ++r)
    row_of_seq[std::lround(run.log_states.number(r, "seq"))] = r;
  std::size_t compared = 0, differing = 0;
  for (const json& s : samples) {
    const auto row = row_of_seq.find(s.at("seq").get<long>());
    ASSERT_NE(row, row_of_seq.end()) << "seq " << s.at("seq") << " is not in the log";
    const Csv& csv = run.log_states;
    bool same = s.at("stamp_s").get<double>() == csv.number(row->second, "stamp_s") &&
                s.at("base_x_m").get<double>() == csv.number(row->second, "base_x_m");
    for (int i = 0; i < 3; ++i) {
      const std::string at = "[" + std::to_string(i) + "]";
      same = same && s.at("q").at(i).get<double>() == csv.number(row->second, "q" + at) &&
             s.at("dq").at(i).get<double>() == csv.number(row->second, "dq" + at) &&
             s.at("tau_applied").at(i).get<double>() == csv.number(row->second, "tau_applied" + at);
    }
    differing += same ? 0 : 1;
    ++compared;
  }
  EXPECT_GT(compared, 0u);
  EXPECT_EQ(differing, 0u) << "of " << compared << " samples";
}

void expect_advertised_like_the_log(const json& client, int domain) {
  EXPECT_EQ(client.at("subprotocol"), "foxglove.websocket.v1");
  EXPECT_EQ(client.at("serverInfo").at("metadata").at("domain_id"), std::to_string(domain));
  // trep_scene's channel: Foxglove's own type with its IDL (a client with --all parses every schema).
  for (const auto& [topic, type] : {std::pair{"trep/plant/state", "trep::PlantState"}, std::pair{"trep/viz/scene", "foxglove::SceneUpdate"}}) {
    bool advertised = false;
    for (const json& c : client.at("channels")) {
      if (c.at("topic") != topic) continue;
      advertised = true;
      EXPECT_EQ(c.at("schemaName"), type);
      EXPECT_EQ(c.at("encoding"), "cdr");
      EXPECT_EQ(c.at("schemaEncoding"), "omgidl");
      EXPECT_GT(c.at("schemaBytes").get<int>(), 1000);
    }
    EXPECT_TRUE(advertised) << topic;
  }
  EXPECT_EQ(client.at("channels").size(), 9u);
}

}  // namespace

TEST(LiveView, BadFlagsAndKeysAreOneLineAndExit2) {
  expect_error(run_program(live_view_argv(kDomainFlags, {"--port", "0"})), 2, "--port");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--port", "65536"})), 2, "--port");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--port", "http"})), 2, "--port");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--address", "300.0.0.1"})), 2, "--address");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--address", "localhost"})), 2, "--address");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--queue", "1"})), 2, "--queue");
  expect_error(run_program(live_view_argv(kDomainFlags, {"--colour"})), 2, "--colour");

  TempDir dir;
  auto launch_with = [&](const std::string& live_view_yaml) {
    write_file(dir.file("bad.yaml"), read_file(source("deploy/scenario.yaml")) + "\nlive_view:\n" + live_view_yaml);
    return run_program(launcher_argv(dir.path(), kDomainFlags, {"--live-view"}, dir.file("bad.yaml")));
  };
  expect_error(launch_with("  port: 0\n"), 2, "live_view.port");
  expect_error(launch_with("  address: nowhere\n"), 2, "live_view.address");
  expect_error(launch_with("  enabled: maybe\n"), 2, "live_view.enabled");
  expect_error(launch_with("  colour: blue\n"), 2, "colour");
  write_file(dir.file("sweep.yaml"), "sweep:\n  law: [pivs, pinv]\nlive_view:\n  enabled: true\n");
  expect_error(run_program(launcher_argv(dir.path(), kDomainFlags, {}, dir.file("sweep.yaml"))), 2, "live_view: serves one graph");
  write_file(dir.file("sweep.yaml"), "sweep:\n  law: [pivs, pinv]\n");
  expect_error(run_program(launcher_argv(dir.path(), kDomainFlags, {"--live-view"}, dir.file("sweep.yaml"))), 2,
               "--live-view: the live view serves one graph");
  EXPECT_TRUE(processes_on_domain(kDomainFlags).empty());
}

TEST(LiveView, APortInUseIsOneClearLineBeforeAnyDds) {
  const DomainShmGuard shm_guard{kDomainAlone};
  const BusyPort busy(kPortBusy);
  ASSERT_TRUE(busy.listening);
  const ProgramResult r = run_program(live_view_argv(kDomainAlone, {"--port", std::to_string(kPortBusy)}), {},
                                      std::chrono::seconds(30));
  expect_error(r, 2, "cannot listen on 127.0.0.1:" + std::to_string(kPortBusy) + ": Address already in use");
  EXPECT_TRUE(processes_on_domain(kDomainAlone).empty());
}

TEST(LiveView, StopsCleanlyOnSigtermWithAClientConnected) {
  const DomainShmGuard shm_guard{kDomainAlone};
  TempDir dir;
  ChildProcess view("trep_live_view", live_view_argv(kDomainAlone, {"--port", std::to_string(kPortAlone), "--graph", "alone"}),
                    {{"TREP_DOMAIN", std::to_string(kDomainAlone)}}, dir.file("view.out"), dir.file("view.err"));
  ChildProcess client("client", client_argv(kPortAlone, {"--all", "--keep", "trep/lifecycle", "--out", dir.file("client.json")}),
                      {}, dir.file("client.out"), dir.file("client.err"));
  // Connected once the server's own READY status (latched, replayed on subscribe) has arrived.
  bool connected = false;
  for (int i = 0; i < 300 && !connected; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    connected = read_file(dir.file("view.err")).find("client 1 connected") != std::string::npos;
  }
  ASSERT_TRUE(connected) << read_file(dir.file("view.err"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto t0 = std::chrono::steady_clock::now();
  view.send_signal(SIGTERM);
  const std::optional<int> status = view.wait_for(std::chrono::seconds(5));
  ASSERT_TRUE(status.has_value()) << "the live view did not stop within 5 s of SIGTERM";
  EXPECT_EQ(*status, 0) << read_file(dir.file("view.err"));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  // The client saw the server close the connection, and had decoded the server's own status.
  const std::optional<int> client_status = client.wait_for(std::chrono::seconds(10));
  ASSERT_TRUE(client_status.has_value());
  EXPECT_EQ(*client_status, 0) << read_file(dir.file("client.err"));
  const json summary = json::parse(read_file(dir.file("client.json")));
  ASSERT_FALSE(summary.at("samples").at("trep/lifecycle").empty());
  EXPECT_EQ(summary.at("samples").at("trep/lifecycle").at(0).at("process"), "trep_live_view");
  EXPECT_EQ(summary.at("serverInfo").at("metadata").at("graph"), "alone");
  EXPECT_NE(read_file(dir.file("view.err")).find("client 1 (127.0.0.1:"), std::string::npos) << "the per-client summary";
  EXPECT_TRUE(processes_on_domain(kDomainAlone).empty());
}

TEST(LiveView, FoxgloveClientDecodesARealTimeGraphAt1kHzEqualToTheLog) {
  const DomainShmGuard shm_guard{kDomainRealtime};
  const LiveRun run = run_graph_with_client(kDomainRealtime, kPortRealtime, "realtime", false);
  ASSERT_FALSE(run.client.is_null());
  expect_advertised_like_the_log(run.client, kDomainRealtime);
  expect_samples_equal_the_log(run);
  const json& samples = run.client.at("samples").at("trep/plant/state");
  const double n = static_cast<double>(samples.size());
  // The rate of the stream the client got, on the plant's clock: the live view runs at normal
  // priority below the real-time loop, so on a loaded machine (CI: 2 cores, another test beside)
  // it forwards a 4 s run over up to 7 s of wall time, late but whole.
  const double span_s = samples.back().at("stamp_s").get<double>() - samples.front().at("stamp_s").get<double>();
  const double forwarded_over_s = (std::stod(run.client.at("last_timestamp_ns").at("trep/plant/state").get<std::string>()) -
                                   std::stod(run.client.at("first_timestamp_ns").at("trep/plant/state").get<std::string>())) *
                                  1e-9;
  ASSERT_GT(span_s, 1.0);
  EXPECT_NEAR((n - 1) / span_s, 1000.0, 100.0) << n << " samples over " << span_s << " s of plant time";
  std::printf("%.0f states over %.3f s of plant time, forwarded over %.3f s of wall time\n", n, span_s, forwarded_over_s);
  // Nothing dropped on the way: consecutive seqs from the first forwarded to the last.
  EXPECT_EQ(samples.back().at("seq").get<long>() - samples.front().at("seq").get<long>() + 1, static_cast<long>(n));
  EXPECT_NE(run.launcher_err.find(", 0 dropped (queue full)"), std::string::npos) << run.launcher_err;
  EXPECT_TRUE(processes_on_domain(kDomainRealtime).empty());
}

TEST(LiveView, ForwardsEveryLockstepSampleWhileAnotherClientComesAndGoes) {
  const DomainShmGuard shm_guard{kDomainLockstep};
  const LiveRun run = run_graph_with_client(kDomainLockstep, kPortLockstep, "lockstep", true);
  ASSERT_FALSE(run.client.is_null());
  expect_advertised_like_the_log(run.client, kDomainLockstep);
  expect_samples_equal_the_log(run);
  // The plant waited for the live view's readers (the catalog lists it), not for the client, which
  // subscribes during the graph's start-up: from its first state on it got every one, to the last.
  const json& samples = run.client.at("samples").at("trep/plant/state");
  ASSERT_FALSE(samples.empty());
  const long first_seq = samples.front().at("seq").get<long>();
  EXPECT_LT(first_seq, 400) << "the client subscribed late in the run\n" << run.launcher_err;
  EXPECT_EQ(samples.back().at("seq").get<long>(), 3999);
  EXPECT_EQ(static_cast<long>(samples.size()), 4000 - first_seq) << run.launcher_err;
  EXPECT_EQ(run.log_states.rows.size(), 4000u);
  EXPECT_NE(run.launcher_err.find("client 1 ("), std::string::npos) << run.launcher_err;
  EXPECT_NE(run.launcher_err.find("client 2 ("), std::string::npos) << run.launcher_err;
  EXPECT_TRUE(processes_on_domain(kDomainLockstep).empty());
}
