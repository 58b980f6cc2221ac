// DDS Security on the real graph: the launcher's --secure runs every process with its role's
// identity and grants (deploy/security/make_security.sh), and the graph refuses whoever has none.
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <set>
#include <sstream>
#include <thread>

#include "../support/capture.hpp"
#include "../support/programs.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/topics.hpp"

using namespace trep::test_support;
using namespace std::chrono_literals;

namespace {

constexpr int kDomainBitForBit = 180;
constexpr int kDomainUnauthenticated = 181;
constexpr int kDomainNoGrant = 182;
constexpr int kDomainForged = 183;
constexpr int kDomainCertificates = 184;
constexpr int kDomainWire = 185;

// The security material of one test, made by the repo's script.
struct SecurityDir {
  SecurityDir() {
    const ProgramResult made = run_program({source("deploy/security/make_security.sh"), dir.path()});
    EXPECT_EQ(made.status, 0) << made.err;
  }
  std::string path() const { return dir.path(); }
  std::string file(const std::string& name) const { return dir.file(name); }
  TempDir dir{"trep_security"};
};

void openssl(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/openssl"};
  argv.insert(argv.end(), args.begin(), args.end());
  const ProgramResult r = run_program(argv);
  ASSERT_EQ(r.status, 0) << r.err;
}

// A certificate for `subject`'s key in `dir`/`role`, signed by `ca` (cert, key), valid `days` (-1: expired).
void issue_certificate(const std::string& role_dir, const std::string& ca_cert, const std::string& ca_key, int days) {
  openssl({"req", "-new", "-key", role_dir + "/key.pem", "-subj", "/O=TREP-R/CN=trep_plant_sim", "-out", role_dir + "/cert.csr"});
  openssl({"x509", "-req", "-in", role_dir + "/cert.csr", "-CA", ca_cert, "-CAkey", ca_key, "-CAcreateserial", "-CAserial",
           role_dir + "/ca.srl", "-days", std::to_string(days), "-out", role_dir + "/cert.pem"});
}

void make_ca(const std::string& dir, const std::string& name) {
  openssl({"ecparam", "-name", "prime256v1", "-genkey", "-noout", "-out", dir + "/" + name + ".key"});
  openssl({"req", "-x509", "-new", "-key", dir + "/" + name + ".key", "-subj", "/O=Elsewhere/CN=" + name, "-days", "30",
           "-out", dir + "/" + name + ".pem"});
}

std::vector<std::string> secure_flags(const SecurityDir& security) {
  return {"--law", "pivs", "--no-plots", "--secure", "--security-dir", security.path()};
}

trep::dds::DdsOptions options_of(int domain, const std::string& graph, const std::string& security_dir,
                                 const std::string& identity) {
  trep::dds::DdsOptions o(domain, source("deploy/qos.xml"), graph);
  o.security_dir = security_dir;
  o.identity = identity;
  return o;
}

}  // namespace

// Security changes who may talk, not what is said: the lockstep metrics are the plain run's.
TEST(Security, TheSecureScenarioEqualsThePlainOneBitForBit) {
  SecurityDir security;
  const ScenarioRun plain = run_scenario(kDomainBitForBit, {"--law", "pivs", "--no-plots"});
  const ScenarioRun secure = run_scenario(kDomainBitForBit, secure_flags(security));
  ASSERT_EQ(plain.result.status, 0) << plain.result.err;
  ASSERT_EQ(secure.result.status, 0) << secure.result.err;
  EXPECT_FALSE(secure.metrics_text.empty());
  EXPECT_EQ(secure.metrics_text, plain.metrics_text);
  EXPECT_EQ(secure.result.err.find("SECURITY"), std::string::npos) << "Fast DDS reported a security error:\n" << secure.result.err;
  EXPECT_TRUE(processes_on_domain(kDomainBitForBit).empty());
  EXPECT_TRUE(trep::shm_port_files(kDomainBitForBit).empty());
}

// Endpoint discovery is protected: every endpoint announcement of the secure graph goes out over the
// secure built-in publications and subscriptions writers (signed, 0xff0003c2 and 0xff0004c2), none
// over the plain ones (0x000003c2, 0x000004c2) that a graph without security announces on.
TEST(Security, EveryEndpointOfTheSecureGraphIsAnnouncedSigned) {
  SecurityDir security;
  TempDir dir;
  LoopbackCapture capturing(dir, kDomainWire);
  const ScenarioRun secure = run_scenario(kDomainWire, secure_flags(security));  // deploy/qos.xml: discovery over UDP
  const std::string capture = capturing.stop();
  ASSERT_EQ(secure.result.status, 0) << secure.result.err;
  int plain_announcements = 0, secure_announcements = 0;
  std::set<std::string> announced;
  for (const std::string& line : tshark_fields(capture, "rtps.param.topicName", {"rtps.sm.wrEntityId", "rtps.param.topicName"})) {
    std::istringstream columns(line);
    std::string writers, topics;
    std::getline(columns, writers, '\t');
    std::getline(columns, topics, '\t');
    std::istringstream writer_list(writers), topic_list(topics);
    for (std::string writer; std::getline(writer_list, writer, ',');) {
      if (writer == "0x000003c2" || writer == "0x000004c2") ++plain_announcements;
      if (writer == "0xff0003c2" || writer == "0xff0004c2") ++secure_announcements;
    }
    for (std::string topic; std::getline(topic_list, topic, ',');) announced.insert(topic);
  }
  EXPECT_EQ(plain_announcements, 0);
  EXPECT_GT(secure_announcements, 0);
  for (const trep::topics::Topic* topic : trep::topics::all()) EXPECT_EQ(announced.count(topic->name), 1u) << topic->name;
  // Signed: the secure submessages' prefixes (SEC_PREFIX) are on the wire.
  EXPECT_FALSE(tshark_fields(capture, "rtps.sm.id == 0x31", {"frame.number"}).empty());
}

// A participant without DDS Security, in the graph's own partition, on the graph's domain: it
// matches none of the graph's endpoints and receives nothing, while the secure graph runs.
TEST(Security, AnUnauthenticatedParticipantMatchesNothingAndReceivesNothing) {
  SecurityDir security;
  const std::string graph = "sec181";
  trep::dds::Participant outsider("trep_controller", options_of(kDomainUnauthenticated, graph, "", ""));
  std::atomic<int> states{0}, commands{0};
  trep::dds::Reader<trep::PlantState, trep::PlantStatePubSubType> state_reader(
      outsider, trep::topics::kPlantState.name, trep::topics::kPlantState.reader_profile,
      [&](const trep::PlantState&, const auto&) { ++states; });
  trep::dds::Reader<trep::JointCommand, trep::JointCommandPubSubType> command_reader(
      outsider, trep::topics::kCommand.name, trep::topics::kCommand.reader_profile,
      [&](const trep::JointCommand&, const auto&) { ++commands; });
  std::vector<std::string> flags = secure_flags(security);
  flags.insert(flags.end(), {"--graph", graph});
  const ScenarioRun secure = run_scenario(kDomainUnauthenticated, flags);
  ASSERT_EQ(secure.result.status, 0) << secure.result.err;
  EXPECT_EQ(states.load(), 0);
  EXPECT_EQ(commands.load(), 0);
  EXPECT_EQ(state_reader.matched(), 0);
  EXPECT_EQ(command_reader.matched(), 0);
}

// trep_topic's identity may read but not write the command: Fast DDS refuses the writer locally,
// and so does trep-topic pub even when forced.
TEST(Security, AnIdentityWithoutTheGrantCannotCreateTheCommandWriter) {
  SecurityDir security;
  trep::dds::Participant tool("trep_topic", options_of(kDomainNoGrant, "sec182", security.path(), ""));
  trep::dds::Reader<trep::JointCommand, trep::JointCommandPubSubType> allowed(
      tool, trep::topics::kCommand.name, trep::topics::kCommand.reader_profile, [](const trep::JointCommand&, const auto&) {});
  try {
    trep::dds::Writer<trep::JointCommand, trep::JointCommandPubSubType> refused(tool, trep::topics::kCommand.name,
                                                                               trep::topics::kCommand.writer_profile);
    ADD_FAILURE() << "a command writer was created with trep_topic's read-only grant";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("identity 'trep_topic' has no grant to publish"), std::string::npos) << e.what();
  }
  const ProgramResult pub = run_program({binary("tools/trep_topic/trep-topic"), "pub", trep::topics::kCommand.name,
                                         "{seq: 0}", "--force", "--domain", std::to_string(kDomainNoGrant), "--graph",
                                         "sec182", "--security", security.path(), "--timeout", "1"});
  EXPECT_EQ(pub.status, 2) << pub.out << pub.err;
  EXPECT_NE(pub.err.find("identity 'trep_topic' has no grant to publish it"), std::string::npos) << pub.err;
  // The operator's identity may write the e-stop, and nothing that moves the robot.
  trep::dds::Participant operator_tool("trep_operator", options_of(kDomainNoGrant, "sec182", security.path(), ""));
  EXPECT_NO_THROW((trep::dds::Writer<trep::EStop, trep::EStopPubSubType>(operator_tool, trep::topics::kBridgeEstop.name,
                                                                         trep::topics::kBridgeEstop.writer_profile)));
  EXPECT_THROW((trep::dds::Writer<trep::PlantState, trep::PlantStatePubSubType>(
                   operator_tool, trep::topics::kPlantState.name, trep::topics::kPlantState.writer_profile)),
               std::runtime_error);
}

// An authenticated identity (trep_topic's, with a real certificate) with a permissions document
// granting it everything, signed by a CA of its own: it may create the command writer locally and
// names itself trep_controller, but the plant's side refuses its permissions, so the plant obeys
// its controller only and the run is the plain one.
TEST(Security, AForgedPermissionsDocumentIsRefusedByTheGraph) {
  SecurityDir security;
  TempDir forged("trep_forged");
  make_ca(forged.path(), "permissions_ca");
  std::filesystem::copy_file(security.file("identity_ca.pem"), forged.file("identity_ca.pem"));
  std::filesystem::create_directory(forged.file("trep_topic"));
  for (const char* f : {"cert.pem", "key.pem"})
    std::filesystem::copy_file(security.file(std::string("trep_topic/") + f), forged.file(std::string("trep_topic/") + f));
  std::string grant = read_file(security.file("trep_topic/permissions.xml"));
  const std::string domains = "</domains>";
  grant.replace(grant.find(domains), domains.size(),
                domains + "\n        <publish><topics><topic>*</topic></topics><partitions><partition>*</partition></partitions></publish>");
  write_file(forged.file("trep_topic/permissions.xml"), grant);
  openssl({"smime", "-sign", "-text", "-in", forged.file("trep_topic/permissions.xml"), "-out",
           forged.file("trep_topic/permissions.p7s"), "-signer", forged.file("permissions_ca.pem"), "-inkey",
           forged.file("permissions_ca.key")});
  openssl({"smime", "-sign", "-text", "-in", security.file("governance.xml"), "-out", forged.file("governance.p7s"),
           "-signer", forged.file("permissions_ca.pem"), "-inkey", forged.file("permissions_ca.key")});

  const std::string graph = "sec183";
  trep::dds::Participant impostor(trep::dds::kControllerParticipant,
                                  options_of(kDomainForged, graph, forged.path(), "trep_topic"));
  trep::dds::Writer<trep::JointCommand, trep::JointCommandPubSubType> command_writer(
      impostor, trep::topics::kCommand.name, trep::topics::kCommand.writer_profile);
  std::atomic<bool> stop{false};
  std::thread attack([&] {
    trep::JointCommand command;
    command.tau({5.0, -5.0, 5.0});
    for (std::uint64_t seq = 0; !stop; ++seq) {
      command.seq(seq);
      command_writer.write(command);
      std::this_thread::sleep_for(1ms);
    }
  });
  std::vector<std::string> flags = secure_flags(security);
  flags.insert(flags.end(), {"--graph", graph});
  const ScenarioRun secure = run_scenario(kDomainForged, flags);
  stop = true;
  attack.join();
  const ScenarioRun plain = run_scenario(kDomainForged, {"--law", "pivs", "--no-plots"});
  ASSERT_EQ(secure.result.status, 0) << secure.result.err;
  ASSERT_EQ(plain.result.status, 0) << plain.result.err;
  EXPECT_EQ(command_writer.matched(), 0);
  EXPECT_NE(secure.result.err.find("foreign 0"), std::string::npos) << secure.result.err;
  EXPECT_EQ(secure.metrics_text, plain.metrics_text);
}

// A certificate that expired, or that another CA signed, stops the process at start-up with one
// line that says which file and why (Fast DDS alone logs an error and refuses the participant).
TEST(Security, AnExpiredOrForeignCertificateIsRefusedWithAClearMessage) {
  SecurityDir security;
  const std::string role = security.file("trep_plant_sim");
  const auto start_plant = [&] {
    return run_program({binary("plant_sim/trep_plant_sim"), "--domain", std::to_string(kDomainCertificates), "--graph",
                        "sec184", "--security", security.path(), "--start-timeout", "2"});
  };
  issue_certificate(role, security.file("identity_ca.pem"), security.file("private/identity_ca.key"), -1);
  const ProgramResult expired = start_plant();
  EXPECT_EQ(expired.status, 2) << expired.err;
  EXPECT_NE(expired.err.find("the identity certificate of trep_plant_sim (" + role + "/cert.pem) is refused: certificate has expired"),
            std::string::npos)
      << expired.err;

  TempDir elsewhere("trep_other_ca");
  make_ca(elsewhere.path(), "other_ca");
  issue_certificate(role, elsewhere.file("other_ca.pem"), elsewhere.file("other_ca.key"), 30);
  const ProgramResult foreign = start_plant();
  EXPECT_EQ(foreign.status, 2) << foreign.err;
  EXPECT_NE(foreign.err.find("it is not signed by the identity CA"), std::string::npos) << foreign.err;

  // The script reissues what is not signed by its own identity CA.
  const ProgramResult remade = run_program({source("deploy/security/make_security.sh"), security.path()});
  ASSERT_EQ(remade.status, 0) << remade.err;
  EXPECT_NE(remade.out.find("made identity trep_plant_sim"), std::string::npos) << remade.out;
  EXPECT_EQ(remade.out.find("made identity trep_controller"), std::string::npos) << "only the bad identity is reissued";
  EXPECT_TRUE(processes_on_domain(kDomainCertificates).empty());
}
