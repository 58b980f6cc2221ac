// The graph split across two hosts: two network namespaces joined by a veth pair (made and
// removed here; needs root), one launcher in each with --host, discovery through Fast DDS's
// Discovery Server or by unicast to both hosts (discovery_peers), UDP only
// (deploy/qos_multihost.xml), so every sample crosses the link.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "../support/machine_floor.hpp"
#include "../support/programs.hpp"

using namespace trep::test_support;

namespace {

constexpr int kDomainSplit = 186;
constexpr int kDomainLost = 187;
constexpr int kDomainDelay = 188;
constexpr int kDomainServer = 189;
constexpr int kDomainPeers = 222;
constexpr int kDomainSecurePeers = 223;
constexpr int kDomainLostPeers = 224;
constexpr int kDomainServerRestart = 225;
constexpr int kDomainDelayedLockstep = 226;
constexpr int kDomainSlowLink = 227;
constexpr int kDomainPeersOneHost = 228;

// Two hosts on one machine: control (10.231.N.1) and robot (10.231.N.2). With `delay_us` >= 0 the
// link between them runs through a third namespace, where trep_delay_link holds every frame that
// long each way (netem's delay: this kernel has no sch_netem).
class TwoHosts {
 public:
  explicit TwoHosts(int n, long delay_us = -1)
      : tag_(std::to_string(getpid() % 100000) + "_" + std::to_string(n)),
        subnet_("10.231." + std::to_string(n) + ".") {
    try {
      set_up(delay_us);
    } catch (...) {
      remove();  // the destructor does not run for a constructor that throws
      throw;
    }
  }
  ~TwoHosts() { remove(); }
  std::string delay_link_err() const { return read_file(delay_out_.file("err")); }
  // The round trip control -> robot -> control (20 pings): its average in ms, or -1.
  double ping_rtt_ms() const {
    const ProgramResult r = run_program(in(control(), {"/usr/bin/ping", "-q", "-c", "20", "-i", "0.01", address_of("robot")}));
    const std::size_t at = r.out.find("rtt min/avg/max/mdev = ");
    if (at == std::string::npos) return -1;
    const std::size_t avg = r.out.find('/', at + 23) + 1;
    return std::stod(r.out.substr(avg));
  }
  std::string control() const { return "trepc" + tag_; }
  std::string robot() const { return "trepr" + tag_; }
  std::string middle() const { return "trepm" + tag_; }
  std::string control_link() const { return "tvc" + tag_; }
  std::string robot_link() const { return "tvr" + tag_; }
  std::string control_address() const { return subnet_ + "1"; }
  std::string address_of(const std::string& host) const { return subnet_ + (host == "control" ? "1" : "2"); }
  // Packets the robot's end of the link received.
  long robot_rx_packets() const {
    const ProgramResult r =
        run_program({"/usr/sbin/ip", "netns", "exec", robot(), "cat", "/sys/class/net/" + robot_link() + "/statistics/rx_packets"});
    return r.status == 0 ? std::stol(r.out) : -1;
  }
  // The multicast groups joined on either host's interfaces (`ip maddr`).
  std::string multicast_groups() const {
    std::string groups;
    for (const std::string& ns : {control(), robot()}) groups += run_program({"/usr/sbin/ip", "-n", ns, "maddr", "show"}).out;
    return groups;
  }
  // argv run inside namespace `ns`.
  static std::vector<std::string> in(const std::string& ns, std::vector<std::string> argv) {
    argv.insert(argv.begin(), {"/usr/sbin/ip", "netns", "exec", ns});
    return argv;
  }

 private:
  // Namespaces and links; with a delay, the middle namespace and its delay line.
  void set_up(long delay_us) {
    ip({"netns", "add", control()});
    ip({"netns", "add", robot()});
    if (delay_us < 0) {
      ip({"link", "add", control_link(), "type", "veth", "peer", "name", robot_link()});
    } else {
      ip({"netns", "add", middle()});
      ip({"link", "add", control_link(), "type", "veth", "peer", "name", "tmc" + tag_});
      ip({"link", "add", robot_link(), "type", "veth", "peer", "name", "tmr" + tag_});
      for (const std::string& end : {"tmc" + tag_, "tmr" + tag_}) {
        ip({"link", "set", end, "netns", middle()});
        ip({"-n", middle(), "link", "set", end, "up"});
      }
    }
    ip({"link", "set", control_link(), "netns", control()});
    ip({"link", "set", robot_link(), "netns", robot()});
    ip({"-n", control(), "addr", "add", control_address() + "/24", "dev", control_link()});
    ip({"-n", robot(), "addr", "add", subnet_ + "2/24", "dev", robot_link()});
    for (const std::string& ns : {control(), robot()}) ip({"-n", ns, "link", "set", "lo", "up"});
    ip({"-n", control(), "link", "set", control_link(), "up"});
    ip({"-n", robot(), "link", "set", robot_link(), "up"});
    if (delay_us < 0) return;
    // A veth leaves a UDP checksum to the receiving end (checksum offload): a frame that the delay
    // link copies would arrive with it unfilled and be dropped. The hosts fill it in themselves.
    for (const auto& [ns, link] : {std::pair{control(), control_link()}, std::pair{robot(), robot_link()}}) {
      const ProgramResult r = run_program(in(ns, {"/usr/sbin/ethtool", "-K", link, "tx", "off"}));
      if (r.status != 0) throw std::runtime_error("ethtool -K " + link + " tx off: " + r.err);
    }
    delay_ = std::make_unique<trep::ChildProcess>(
        "delay link", in(middle(), {binary("tests/integration/trep_delay_link"), "tmc" + tag_, "tmr" + tag_, "--delay-us",
                                    std::to_string(delay_us), "--fifo-priority", "85"}),
        trep::ChildProcess::Env{}, delay_out_.file("out"), delay_out_.file("err"));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (delay_link_err().find(" us each way") == std::string::npos && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (delay_link_err().find(" us each way") == std::string::npos)
      throw std::runtime_error("trep_delay_link did not start: " + delay_link_err());
  }
  // Also after a set-up that failed halfway: a link not yet moved is still in this namespace.
  void remove() {
    if (delay_) {
      delay_.reset();  // it says how late it sent the frames
      std::cerr << delay_link_err();
    }
    // Deleting a namespace deletes its end of each veth pair, and with it the other end.
    for (const std::string& ns : {control(), robot(), middle()}) run_program({"/usr/sbin/ip", "netns", "del", ns});
    for (const std::string& link : {control_link(), robot_link()}) run_program({"/usr/sbin/ip", "link", "del", link});
  }
  static void ip(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {"/usr/sbin/ip"};
    argv.insert(argv.end(), args.begin(), args.end());
    const ProgramResult r = run_program(argv);
    if (r.status != 0) throw std::runtime_error("ip " + args.front() + ": " + r.err);
  }
  std::string tag_, subnet_;
  TempDir delay_out_{"trep_delay_link"};
  std::unique_ptr<trep::ChildProcess> delay_;
};

// How the split graph's participants find each other: the discovery server on `host`, or by
// unicast to both hosts' addresses.
std::string server_on(const TwoHosts& hosts, const std::string& host) {
  return "discovery_server: {host: " + host + ", address: " + hosts.address_of(host) + ", port: 11811}\n";
}
std::string peers_of(const TwoHosts& hosts) {
  return "discovery_peers: {control: " + hosts.address_of("control") + ", robot: " + hosts.address_of("robot") + "}\n";
}

// The repo's scenario split: the plant on robot, the rest on control, found by `discovery`.
// `base`: the config split (default the repo's scenario).
std::string write_split_config(const TempDir& dir, const std::string& discovery, const std::string& base = "") {
  std::string config = read_file(base.empty() ? source("deploy/scenario.yaml") : base);
  config.replace(config.find("qos: deploy/qos.xml"), 19, "qos: deploy/qos_multihost.xml");
  config += "graph: split\nhosts:\n  control: [logger, trajectory, controller]\n  robot: [plant]\n" + discovery;
  write_file(dir.file("split.yaml"), config);
  return dir.file("split.yaml");
}

// Both launchers of a split run in the background, their output in files.
struct SplitLaunch {
  SplitLaunch(const TwoHosts& hosts, const std::string& config, int domain, const std::vector<std::string>& flags)
      : robot("robot launcher", TwoHosts::in(hosts.robot(), launcher_argv(robot_out.path(), domain, with_host(flags, "robot"), config)),
              {}, robot_out.file("out"), robot_out.file("err")),
        control("control launcher",
                TwoHosts::in(hosts.control(), launcher_argv(control_out.path(), domain, with_host(flags, "control"), config)),
                {}, control_out.file("out"), control_out.file("err")) {}
  static std::vector<std::string> with_host(std::vector<std::string> flags, const std::string& host) {
    flags.insert(flags.end(), {"--host", host});
    return flags;
  }
  std::string robot_err() const { return read_file(robot_out.file("err")); }
  // Whether the robot's plant reported its graph matched (it runs), waiting 60 s at most.
  bool plant_running() const {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (robot_err().find("graph matched") == std::string::npos && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return robot_err().find("graph matched") != std::string::npos;
  }
  TempDir robot_out{"trep_robot"}, control_out{"trep_control"};
  trep::ChildProcess robot, control;
};


// Both launchers of one split run, the robot's in the background; what each wrote.
struct SplitRun {
  ProgramResult control;
  std::optional<int> robot_status;
  std::string robot_err, control_metrics, robot_metrics;
};
SplitRun run_split(const TwoHosts& hosts, const std::string& config, int domain, const std::vector<std::string>& flags) {
  TempDir robot_out("trep_robot"), control_out("trep_control");
  trep::ChildProcess robot("robot launcher",
                           TwoHosts::in(hosts.robot(), launcher_argv(robot_out.path(), domain, SplitLaunch::with_host(flags, "robot"), config)),
                           {}, robot_out.file("out"), robot_out.file("err"));
  SplitRun run;
  run.control = run_program(TwoHosts::in(hosts.control(), launcher_argv(control_out.path(), domain,
                                                                        SplitLaunch::with_host(flags, "control"), config)), {},
                            std::chrono::seconds(180));
  run.robot_status = robot.wait_for(std::chrono::seconds(30));
  run.robot_err = read_file(robot_out.file("err"));
  run.control_metrics = read_file(control_out.file("metrics.json"));
  run.robot_metrics = read_file(robot_out.file("metrics.json"));
  return run;
}

// A split run that ended well on both hosts, whose samples crossed the link, and whose metrics on
// both hosts are the single-host run's with `flags` (on `domain`) bit for bit.
void expect_the_single_host_run(const TwoHosts& hosts, const SplitRun& split, int domain,
                                const std::vector<std::string>& flags) {
  ASSERT_EQ(split.control.status, 0) << split.control.err;
  ASSERT_TRUE(split.robot_status.has_value());
  EXPECT_EQ(*split.robot_status, 0) << split.robot_err;
  // 4000 commands (and their acknowledgements) reached the plant over the veth link.
  EXPECT_GT(hosts.robot_rx_packets(), 4000);
  const ScenarioRun single = run_scenario(domain, flags);
  ASSERT_EQ(single.result.status, 0) << single.result.err;
  EXPECT_EQ(split.control_metrics, single.metrics_text);
  EXPECT_EQ(split.robot_metrics, single.metrics_text) << "the robot's launcher saw the run live too";
}

}  // namespace

// Lockstep across the link is the single-host run bit for bit, and the samples went over the wire.
TEST(MultiHost, ASplitLockstepGraphEqualsTheSingleHostRunAndCrossesTheLink) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(1);
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, server_on(hosts, "control"));
  const std::vector<std::string> flags = {"--law", "pivs", "--no-plots"};
  const SplitRun split = run_split(hosts, config, kDomainSplit, flags);
  expect_the_single_host_run(hosts, split, kDomainSplit, flags);
  EXPECT_NE(split.control.err.find("starting the discovery server"), std::string::npos) << split.control.err;
}

// Without a server (discovery_peers): every participant announces itself by unicast to both
// hosts' addresses. The run equals the single-host one, it crossed the link, no discovery server
// ran and nobody joined Fast DDS's multicast group.
TEST(MultiHost, APeerDiscoveredSplitNeedsNoServerAndEqualsTheSingleHostRun) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(6);
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, peers_of(hosts));
  const std::vector<std::string> flags = {"--law", "pivs", "--no-plots"};
  SplitLaunch split(hosts, config, kDomainPeers, flags);
  ASSERT_TRUE(split.plant_running()) << split.robot_err();
  const std::string groups = hosts.multicast_groups();  // while every participant exists
  const std::optional<int> control_status = split.control.wait_for(std::chrono::seconds(180));
  const std::optional<int> robot_status = split.robot.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(control_status.has_value() && robot_status.has_value());
  const std::string control_err = read_file(split.control_out.file("err"));
  ASSERT_EQ(*control_status, 0) << control_err;
  EXPECT_EQ(*robot_status, 0) << split.robot_err();
  EXPECT_GT(hosts.robot_rx_packets(), 4000);
  EXPECT_EQ(groups.find("239.255.0.1"), std::string::npos) << groups;
  EXPECT_NE(control_err.find("discovery by unicast to the hosts"), std::string::npos) << control_err;
  EXPECT_EQ(control_err.find("starting the discovery server"), std::string::npos) << control_err;
  const ScenarioRun single = run_scenario(kDomainPeers, flags);
  ASSERT_EQ(single.result.status, 0) << single.result.err;
  EXPECT_EQ(read_file(split.control_out.file("metrics.json")), single.metrics_text);
  EXPECT_EQ(read_file(split.robot_out.file("metrics.json")), single.metrics_text);
}

// By unicast on one host: 6 participants (the launcher's, trajectory, controller, plant, logger,
// scene), so pairs beyond Fast DDS's default initial-peer range (participant ids 0..3) must still
// meet. With the default range some pair never matched (3 runs of 3; checked again with the range
// set back to 4); TREP_DISCOVERY_PEERS widens it whatever the profile says.
TEST(MultiHost, OnOneHostEveryPairOfAGraphFoundByUnicastMatches) {
  TempDir out("trep_peers");
  const std::vector<std::string> flags = {"--law", "pivs", "--no-plots"};
  const ProgramResult peers = run_program(launcher_argv(out.path(), kDomainPeersOneHost, flags, ""),
                                          {{"TREP_DISCOVERY_PEERS", "127.0.0.1"}}, std::chrono::seconds(300));
  ASSERT_EQ(peers.status, 0) << peers.err;
  const ScenarioRun plain = run_scenario(kDomainPeersOneHost, flags);
  ASSERT_EQ(plain.result.status, 0) << plain.result.err;
  EXPECT_EQ(read_file(out.file("metrics.json")), plain.metrics_text);
}

// DDS Security across the two hosts (the Discovery Server of this Fast DDS, 2.9.1, does not
// authenticate its clients: the secure split finds its peers by unicast). Both launchers make or
// check one security folder (make_security.sh takes a lock); the run equals the plain one.
TEST(MultiHost, ASecureSplitEqualsThePlainSingleHostRun) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(7);
  TempDir dir("trep_split"), security("trep_security");
  const std::string config = write_split_config(dir, peers_of(hosts));
  const std::vector<std::string> flags = {"--law", "pivs", "--no-plots"};
  std::vector<std::string> secure_flags = flags;
  secure_flags.insert(secure_flags.end(), {"--secure", "--security-dir", security.path()});
  const SplitRun split = run_split(hosts, config, kDomainSecurePeers, secure_flags);
  EXPECT_EQ(split.control.err.find("SECURITY"), std::string::npos) << split.control.err;
  EXPECT_EQ(split.robot_err.find("SECURITY"), std::string::npos) << split.robot_err;
  expect_the_single_host_run(hosts, split, kDomainSecurePeers, flags);
}

// A lockstep split over a link that delays every frame by 100 us each way (the issue's `tc netem
// delay 100us`; ping proves the delay) is still the single-host run bit for bit: lockstep waits.
TEST(MultiHost, ALockstepSplitOverADelayedLinkStillEqualsTheSingleHostRun) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(9, 100);
  EXPECT_GE(hosts.ping_rtt_ms(), 0.2) << "two 100 us delays per round trip";
  TempDir dir("trep_split");
  const std::vector<std::string> flags = {"--law", "pivs", "--no-plots"};
  const SplitRun split = run_split(hosts, write_split_config(dir, server_on(hosts, "control")), kDomainDelayedLockstep, flags);
  expect_the_single_host_run(hosts, split, kDomainDelayedLockstep, flags);
}

// Real time across a link delayed 100 us each way: the run completes on the wall clock and its
// late periods (the commands that missed their period) are reported.
TEST(MultiHost, RealTimeAcrossTheLinkReportsItsLatePeriods) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(3, 100);
  EXPECT_GE(hosts.ping_rtt_ms(), 0.2) << "two 100 us delays per round trip";
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, server_on(hosts, "control"));
  MachineFloor floor(dir);
  const SplitRun run = run_split(hosts, config, kDomainDelay, {"--law", "pivs", "--no-plots", "--clock", "realtime"});
  // A watchdog's safe stop is the right outcome on a machine that itself stalled past it.
  const bool completed = run.control.status == 0 && run.robot_status == std::optional<int>(0);
  if (const std::string stalled = floor.stalled(); !completed && !stalled.empty())
    GTEST_SKIP() << stalled << "; the robot's launcher said:\n" << run.robot_err;
  ASSERT_EQ(run.control.status, 0) << run.control.err;
  ASSERT_TRUE(run.robot_status.has_value());
  EXPECT_EQ(*run.robot_status, 0) << run.robot_err;
  // Its late periods are reported: the plant's summary counts them always, metrics.json has
  // late_periods only when there were some (none is a possible outcome over a quiet link: seen in CI).
  EXPECT_NE(run.robot_err.find("late commands "), std::string::npos) << run.robot_err;
  EXPECT_NE(run.control.err.find("real-time"), std::string::npos);
}

// A link delayed 1 ms each way: every answer comes a round trip of 2 ms after its state, beyond
// the 1 ms period, so no answer is ever in time and real time ends in the plant's start-up
// watchdog's safe stop (50 x 10 periods), and the robot's launcher says so and fails.
TEST(MultiHost, RealTimeOverALinkSlowerThanThePeriodEndsInTheWatchdogsSafeStop) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(10, 1000);
  EXPECT_GE(hosts.ping_rtt_ms(), 2.0) << "two 1 ms delays per round trip";
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, server_on(hosts, "control"));
  const SplitRun run = run_split(hosts, config, kDomainSlowLink, {"--law", "pivs", "--no-plots", "--clock", "realtime"});
  ASSERT_TRUE(run.robot_status.has_value());
  EXPECT_NE(*run.robot_status, 0) << run.robot_err;
  // 500 periods late in a row: periods 0..499.
  EXPECT_NE(run.robot_err.find("the run ended in a safe stop (watchdog: no usable answer since the start) from period 499"),
            std::string::npos)
      << run.robot_err;
  // Both launchers name the plant's stop, not what ended after it.
  const std::string named = "failed: trep_plant_sim failed (safe stop (watchdog: no usable answer since the start)";
  EXPECT_NE(run.robot_err.find("process 'plant_sim' " + named), std::string::npos) << run.robot_err;
  EXPECT_NE(run.control.status, 0);
  EXPECT_NE(run.control.err.find("process 'plant_sim' on host 'robot' " + named), std::string::npos) << run.control.err;
}

// The control host's processes die mid-run (kill -9, no final status): within the participants'
// 3 s lease the robot's launcher names a process lost on the other host and stops its plant.
// `server_on_robot`: discovery through a server on the robot, else by unicast (discovery_peers).
void expect_the_lost_control_host_named(int n, int domain, bool server_on_robot) {
  TwoHosts hosts(n);
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, server_on_robot ? server_on(hosts, "robot") : peers_of(hosts));
  SplitLaunch split(hosts, config, domain, {"--law", "pivs", "--no-plots"});
  // Once the plant runs, the control host's launcher and its children (killed with it) die.
  ASSERT_TRUE(split.plant_running()) << split.robot_err();
  const auto killed_at = std::chrono::steady_clock::now();
  for (const pid_t p : processes_on_domain(domain))
    if (p != split.robot.pid() && p != split.control.pid()) {
      const std::string comm = read_file("/proc/" + std::to_string(p) + "/comm");
      if (comm.rfind("trep_plant_sim", 0) != 0 && comm.rfind("fast-discovery", 0) != 0) kill(p, SIGKILL);
    }
  split.control.send_signal(SIGKILL);
  const std::optional<int> robot_status = split.robot.wait_for(std::chrono::seconds(30));
  const double detected_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed_at).count();
  ASSERT_TRUE(robot_status.has_value()) << "the robot's launcher did not end";
  EXPECT_NE(*robot_status, 0);
  const std::string err = read_file(split.robot_out.file("err"));
  EXPECT_NE(err.find("on host 'control' lost: its participant left the domain"), std::string::npos) << err;
  EXPECT_LT(detected_s, 8.0) << "lease 3 s, plus the graph's stop";
  split.control.wait_for(std::chrono::seconds(5));
  EXPECT_TRUE(processes_on_domain(domain).empty());
}

// With a discovery server, the server (on the robot) drops the lost participants. (With the server
// on the lost host too, the robot hears of no loss: Fast DDS's clients do not track each other's
// leases; the plant's own fault stops it, 10 s without a command in lockstep.)
TEST(MultiHost, AProcessLostOnTheOtherHostIsReportedByName) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  expect_the_lost_control_host_named(2, kDomainLost, true);
}

// Found by unicast, every participant tracks the others' leases itself.
TEST(MultiHost, AProcessLostOnTheOtherHostIsReportedByNameWithoutAServer) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  expect_the_lost_control_host_named(8, kDomainLostPeers, false);
}

// Kills the control launcher's discovery server once the graph has matched: after its last
// discovery change, the trajectory dropping its state reader once its plan is out, which only the
// server relays. Killed before it did, the plant's reliable writer keeps waiting on the gone reader,
// its history fills (5,000 samples) and the run stalls (seen: 4 runs in 14; the README says so).
void kill_the_server_after_matching(const SplitLaunch& split) {
  const auto plan_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (read_file(split.control_out.file("err")).find("published plan") == std::string::npos &&
         std::chrono::steady_clock::now() < plan_deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(read_file(split.control_out.file("err")).find("published plan"), std::string::npos)
      << read_file(split.control_out.file("err"));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  // The control launcher's server is its child (ip netns exec becomes the launcher itself).
  pid_t server = 0;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string stat = read_file(entry.path().string() + "/stat");
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos || stat.find("(fast-discovery") == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    std::string state;
    pid_t parent = 0;
    rest >> state >> parent;
    if (parent == split.control.pid()) server = static_cast<pid_t>(std::stol(entry.path().filename().string()));
  }
  ASSERT_NE(server, 0) << "no fast-discovery-server under the control launcher";
  kill(server, SIGKILL);
}

// The discovery server only introduces participants: killed once the graph has matched, the run
// goes on to its end.
TEST(MultiHost, TheDiscoveryServerStoppedMidRunDoesNotStopTheRun) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(5);
  TempDir dir("trep_split");
  const std::string config = write_split_config(dir, server_on(hosts, "control"), write_line_and_hold_config(dir, 10));
  SplitLaunch split(hosts, config, kDomainServer, {"--law", "pivs", "--no-plots"});
  ASSERT_TRUE(split.plant_running()) << split.robot_err();
  kill_the_server_after_matching(split);
  if (HasFatalFailure()) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  const std::optional<int> control_status = split.control.wait_for(std::chrono::seconds(60));
  const std::optional<int> robot_status = split.robot.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(control_status.has_value() && robot_status.has_value());
  EXPECT_EQ(*control_status, 0) << read_file(split.control_out.file("err"));
  EXPECT_EQ(*robot_status, 0) << read_file(split.robot_out.file("err"));
  EXPECT_FALSE(read_file(split.control_out.file("metrics.json")).empty());
}

// The server killed mid-run and restarted by hand (README "Two computers"): the graph's clients,
// which noticed its loss within the 3 s lease, introduce themselves to it again, so a process that
// joins later (trep-topic, on the robot) finds both hosts' processes within 5 s of the restart,
// and the run, which never needed the server, goes on to its end.
TEST(MultiHost, ARestartedDiscoveryServerIntroducesALateJoinerWithinFiveSeconds) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  TwoHosts hosts(4);
  TempDir dir("trep_split");
  // 92 s of plant time: a lockstep run that lasts beyond the restart and the late join (15-30 s wall).
  const std::string config = write_split_config(dir, server_on(hosts, "control"), write_line_and_hold_config(dir, 90));
  SplitLaunch split(hosts, config, kDomainServerRestart, {"--law", "pivs", "--no-plots"});
  ASSERT_TRUE(split.plant_running()) << split.robot_err();
  kill_the_server_after_matching(split);
  if (HasFatalFailure()) return;
  std::this_thread::sleep_for(std::chrono::seconds(4));  // past the lease: every client has dropped the server
  const std::string locator = hosts.control_address() + ":11811";
  trep::ChildProcess restarted("discovery server",
                               TwoHosts::in(hosts.control(), {"/usr/bin/fast-discovery-server", "-i", "0", "-l",
                                                              hosts.control_address(), "-p", "11811", "-x",
                                                              source("deploy/discovery_server.xml")}),
                               {}, dir.file("server.out"), dir.file("server.err"));
  const auto restarted_at = std::chrono::steady_clock::now();
  const ProgramResult late = run_program(
      TwoHosts::in(hosts.robot(), {binary("tools/trep_topic/trep-topic"), "list", "--domain", std::to_string(kDomainServerRestart),
                                   "--timeout", "5", "--qos", source("deploy/qos_multihost.xml")}),
      {{"ROS_DISCOVERY_SERVER", locator}}, std::chrono::seconds(30));
  const double late_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - restarted_at).count();
  EXPECT_EQ(late.status, 0) << late.err;
  EXPECT_NE(late.out.find("writer trep_plant_sim"), std::string::npos) << late.out << late.err;
  EXPECT_NE(late.out.find("writer trep_controller"), std::string::npos) << late.out << late.err;
  EXPECT_LT(late_s, 8.0) << "trep-topic listens 5 s at most, and starts and ends within 3";
  EXPECT_FALSE(split.control.wait_for(std::chrono::seconds(0)).has_value()) << "the run was over before the late join";

  const std::optional<int> control_status = split.control.wait_for(std::chrono::seconds(120));
  const std::optional<int> robot_status = split.robot.wait_for(std::chrono::seconds(30));
  ASSERT_TRUE(control_status.has_value() && robot_status.has_value());
  EXPECT_EQ(*control_status, 0) << read_file(split.control_out.file("err"));
  EXPECT_EQ(*robot_status, 0) << read_file(split.robot_out.file("err"));
}
