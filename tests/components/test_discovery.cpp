// How a participant finds the others, from the launcher's environment and whether it is secure.
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

#include "trep/components/dds.hpp"
#include "trep/components/paths.hpp"

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::IPLocator;
using trep::dds::SplitDiscovery;

// What use_discovery_from_env throws for `qos` and the environment ("" if it accepts them).
std::string discovery_error(fdds::DomainParticipantQos& qos, bool secure) {
  try {
    trep::dds::use_discovery_from_env(qos, false, secure);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

class Discovery : public ::testing::Test {
 protected:
  void SetUp() override {
    unsetenv("ROS_DISCOVERY_SERVER");
    unsetenv(trep::dds::kDiscoveryPeersVariable);
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    ASSERT_EQ(factory->load_XML_profiles_file(trep::source_path("deploy/qos.xml")), ReturnCode_t::RETCODE_OK);
    ASSERT_EQ(factory->get_participant_qos_from_profile("trep_participant", qos), ReturnCode_t::RETCODE_OK);
  }
  void TearDown() override { unsetenv(trep::dds::kDiscoveryPeersVariable); }
  std::uint32_t initial_peers_range() const {
    for (const auto& transport : qos.transport().user_transports)
      if (auto* udp = dynamic_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(transport.get()))
        return udp->maxInitialPeersRange;
    return 0;
  }
  fdds::DomainParticipantQos qos;
};

TEST_F(Discovery, APlainParticipantKeepsTheProfilesMulticastDiscovery) {
  EXPECT_EQ(trep::dds::use_discovery_from_env(qos), SplitDiscovery::none);
  EXPECT_FALSE(qos.wire_protocol().builtin.metatrafficMulticastLocatorList.empty());
  EXPECT_TRUE(qos.wire_protocol().builtin.initialPeersList.empty());
}

// Fast DDS 2.9.1's handshakes race when discovery arrives on two threads (multicast and unicast).
TEST_F(Discovery, ASecureParticipantListensForDiscoveryOnOneUnicastLocatorOfThisMachine) {
  EXPECT_EQ(trep::dds::use_discovery_from_env(qos, false, true), SplitDiscovery::secure_loopback);
  const auto& builtin = qos.wire_protocol().builtin;
  EXPECT_EQ(builtin.discovery_config.discoveryProtocol, eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE);
  EXPECT_TRUE(builtin.metatrafficMulticastLocatorList.empty());
  EXPECT_EQ(builtin.metatrafficUnicastLocatorList.size(), 1u);
  ASSERT_EQ(builtin.initialPeersList.size(), 1u);
  EXPECT_EQ(IPLocator::ip_to_string(*builtin.initialPeersList.begin()), "127.0.0.1");
  EXPECT_GE(initial_peers_range(), trep::dds::kParticipantsPerHost);
}

TEST_F(Discovery, TheSplitGraphsPeersReplaceTheLoopbackOneOfASecureParticipant) {
  setenv(trep::dds::kDiscoveryPeersVariable, "10.0.0.1;10.0.0.2", 1);
  EXPECT_EQ(trep::dds::use_discovery_from_env(qos, false, true), SplitDiscovery::peers);
  EXPECT_EQ(qos.wire_protocol().builtin.initialPeersList.size(), 2u);
  EXPECT_TRUE(qos.wire_protocol().builtin.metatrafficMulticastLocatorList.empty());
}

TEST_F(Discovery, ASecureParticipantWithoutItsOwnUdpTransportIsRefusedInOneLine) {
  fdds::DomainParticipantQos builtin_transports;  // Fast DDS's defaults: built-in transports
  const std::string error = discovery_error(builtin_transports, true);
  EXPECT_NE(error.find("a secure participant's discovery on this machine: the QoS profile must give its own UDPv4 transport"),
            std::string::npos)
      << error;
}

TEST_F(Discovery, ABadPeerAddressIsRefusedWithTheVariable) {
  setenv(trep::dds::kDiscoveryPeersVariable, "10.0.0.1;robot", 1);
  const std::string error = discovery_error(qos, false);
  EXPECT_NE(error.find("TREP_DISCOVERY_PEERS: expected IPv4 addresses"), std::string::npos) << error;
}

}  // namespace
