// DDS traffic never leaves the machine: the graph runs in a private network namespace that also
// has a veth link with an address; the default QoS profile must keep every packet on loopback.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fmt/format.h>

#include "../support/programs.hpp"

using namespace trep::test_support;

namespace {

constexpr int kDomainLoopback = 75;

// A namespace "host" of this test with one veth link to the machine (removed on destruction).
class TestHost {
 public:
  TestHost() : ns_(fmt::format("trep_lo_{}", getpid())), veth_(fmt::format("trepv{}", getpid() % 100000)) {
    const std::string inner = veth_ + "b";
    ok_ = ip({"netns", "add", ns_}) && ip({"link", "add", veth_ + "a", "type", "veth", "peer", "name", inner}) &&
          ip({"link", "set", inner, "netns", ns_}) &&
          in_ns({"/usr/sbin/sysctl", "-q", "-w", "net.ipv6.conf.all.disable_ipv6=1"}) &&
          in_ns({"/usr/sbin/ip", "addr", "add", "10.213.0.2/24", "dev", inner}) &&
          in_ns({"/usr/sbin/ip", "link", "set", inner, "up"}) && in_ns({"/usr/sbin/ip", "link", "set", "lo", "up"}) &&
          ip({"link", "set", veth_ + "a", "up"});
  }
  ~TestHost() {
    ip({"netns", "del", ns_});  // takes the veth pair with it
  }
  bool ok() const { return ok_; }
  long tx_packets() const {
    const ProgramResult r = run_program({"/usr/sbin/ip", "netns", "exec", ns_, "/bin/cat",
                                         "/sys/class/net/" + veth_ + "b/statistics/tx_packets"});
    return r.status == 0 ? std::stol(r.out) : -1;
  }
  std::vector<std::string> exec(const std::vector<std::string>& argv) const {
    std::vector<std::string> full = {"/usr/sbin/ip", "netns", "exec", ns_};
    full.insert(full.end(), argv.begin(), argv.end());
    return full;
  }

 private:
  static bool ip(std::vector<std::string> args) {
    args.insert(args.begin(), "/usr/sbin/ip");
    return run_program(args).status == 0;
  }
  bool in_ns(const std::vector<std::string>& argv) const { return run_program(exec(argv)).status == 0; }

  std::string ns_, veth_;
  bool ok_ = false;
};

}  // namespace

TEST(LoopbackOnly, TheGraphSendsNothingOnOtherInterfaces) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root";
  const TestHost host;
  ASSERT_TRUE(host.ok()) << "cannot create the test network namespace";
  const long before = host.tx_packets();
  ASSERT_GE(before, 0);
  TempDir out;
  const ProgramResult r = run_program(host.exec({binary("deploy/trep_launch"), "--config", source("deploy/scenario.yaml"),
                                                 "--bin-dir", TREP_BINARY_DIR, "--out", out.path(), "--domain",
                                                 std::to_string(kDomainLoopback), "--law", "pivs"}),
                                      {}, std::chrono::seconds(120));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(host.tx_packets() - before, 0) << "DDS sent packets on a non-loopback interface";
}
