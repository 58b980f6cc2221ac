// The topic catalog against the compiled types and the QoS file, and the DynamicTypes codec of
// trep_inspect against the generated type support (encode from YAML, decode, describe).
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastrtps/types/DynamicType.h>
#include <gtest/gtest.h>
#include <trepPubSubTypes.h>

#include <memory>
#include <set>
#include <string>

#include "trep/components/dds.hpp"
#include "trep/components/topics.hpp"
#include "trep/inspect/decode.hpp"

using namespace trep;

TEST(TopicCatalog, EveryTopicOnceWithItsCompiledTypeAndMatchingProfiles) {
  std::set<std::string> names;
  ASSERT_EQ(topics::all().size(), 9u);
  for (const topics::Topic* t : topics::all()) {
    EXPECT_TRUE(names.insert(t->name).second) << t->name;
    EXPECT_EQ(std::string(t->name).rfind("trep/", 0), 0u) << t->name;
    std::unique_ptr<eprosima::fastdds::dds::TopicDataType> support(t->make_type_support());
    EXPECT_EQ(support->getName(), std::string(t->type_name)) << t->name;
    EXPECT_TRUE(inspect::compiled_type(t->type_name)) << t->type_name;
    const bool stream = t->role == topics::Role::Stream;
    const char* latched_writer = t == &topics::kLifecycle ? trep::dds::kStatusWriterProfile : trep::dds::kLatchedWriterProfile;
    EXPECT_EQ(std::string(t->writer_profile), stream ? trep::dds::kStreamWriterProfile : latched_writer) << t->name;
    // One writer per process on trep/lifecycle: its readers keep every writer's sample.
    const char* latched_reader = t == &topics::kLifecycle ? trep::dds::kStatusReaderProfile : trep::dds::kLatchedReaderProfile;
    EXPECT_EQ(std::string(t->reader_profile), stream ? trep::dds::kStreamReaderProfile : latched_reader) << t->name;
    EXPECT_EQ(topics::find(t->name), t);
  }
  EXPECT_EQ(topics::find("trep/nothing"), nullptr);
  EXPECT_EQ(topics::find_by_type("trep::EStop"), &topics::kBridgeEstop);
  EXPECT_TRUE(topics::kCommand.moves_robot);
  EXPECT_TRUE(topics::kPlantState.moves_robot);
  EXPECT_FALSE(topics::kBridgeEstop.moves_robot);
  EXPECT_STREQ(trep::dds::kPlantStateTopic, "trep/plant/state");
  // Foxglove's own type on the wire, as its omgidl readers name it.
  EXPECT_EQ(topics::find_by_type("foxglove::SceneUpdate"), &topics::kScene);
  EXPECT_FALSE(topics::kScene.moves_robot);  // the older names stay
}

TEST(TopicCatalog, ReadersAndWritersByProcessName) {
  EXPECT_TRUE(topics::read_by(topics::kPlantState, "trep_controller"));
  EXPECT_TRUE(topics::read_by(topics::kPlantState, "trep_logger"));
  EXPECT_TRUE(topics::read_by(topics::kPlantState, "trep_live_view"));  // the last of the list
  EXPECT_FALSE(topics::read_by(topics::kPlantState, "trep_plant_sim"));
  EXPECT_FALSE(topics::read_by(topics::kPlantState, "trep_"));  // whole names only
  EXPECT_FALSE(topics::read_by(topics::kPlantState, ""));
  EXPECT_TRUE(topics::written_by(topics::kPlantState, "trep_hw_bridge"));
  EXPECT_TRUE(topics::read_by(topics::kDiagnostics, "trep_launch"));
  EXPECT_FALSE(topics::written_by(topics::kCommand, "trep_logger"));
}

TEST(TopicCatalog, TheLockstepTransportNamesItsLoopReadersProfile) {
  EXPECT_EQ(topics::parse_loop_transport("reliable"), topics::LoopTransport::Reliable);
  EXPECT_EQ(topics::parse_loop_transport("best_effort"), topics::LoopTransport::BestEffort);
  EXPECT_STREQ(topics::loop_reader_profile(topics::LoopTransport::Reliable), topics::kPlantState.reader_profile);
  EXPECT_STREQ(topics::loop_reader_profile(topics::LoopTransport::BestEffort), trep::dds::kStreamBestEffortReaderProfile);
  EXPECT_STREQ(topics::loop_transport_name(topics::parse_loop_transport("best_effort")), "best_effort");
  try {
    topics::parse_loop_transport("BEST_EFFORT");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("known: reliable, best_effort"), std::string::npos) << e.what();
  }
}

TEST(Inspect, YamlEncodesWhatTheGeneratedTypeDecodesAndBack) {
  const auto type = inspect::compiled_type("trep::JointCommand");
  ASSERT_TRUE(type);
  const auto bytes = inspect::encode_yaml(type, "{seq: 42, mode: COMMAND_VELOCITY, dq_ref: [0.5, -1, 1e-300]}");
  ASSERT_GE(bytes.size(), 4u);
  EXPECT_EQ(bytes[1], 0x01) << "CDR little-endian";
  JointCommandPubSubType support;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<std::uint32_t>(bytes.size());
  JointCommand command;
  ASSERT_TRUE(support.deserialize(&payload, &command));
  EXPECT_EQ(command.seq(), 42u);
  EXPECT_EQ(command.mode(), COMMAND_VELOCITY);
  EXPECT_EQ(command.dq_ref()[2], 1e-300);
  EXPECT_EQ(command.tau()[0], 0.0);

  const inspect::DynamicDecoder decoder("trep::JointCommand");
  std::vector<inspect::Field> fields;
  decoder.decode(bytes.data(), bytes.size(), fields);
  ASSERT_EQ(fields.size(), 9u);
  EXPECT_EQ(fields[0].name, "seq");
  EXPECT_EQ(fields[2].text, "COMMAND_VELOCITY");
  EXPECT_EQ(fields[8].name, "dq_ref[2]");
  EXPECT_EQ(fields[8].text, "1e-300");
  EXPECT_EQ(decoder.decode_json(bytes.data(), bytes.size()),
            R"({"seq":42,"stamp_s":0.0,"mode":"COMMAND_VELOCITY","tau":[0.0,0.0,0.0],"dq_ref":[0.5,-1.0,1e-300]})");
}

TEST(Inspect, BadFieldValuesNameTheMember) {
  const auto plan = inspect::compiled_type("trep::TrajectoryPlan");
  auto error = [&](const std::string& yaml) {
    try {
      inspect::encode_yaml(plan, yaml);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("{segments: [{kind: SEGMENT_LINE, start: [1, 2, 3]}]}"), "segments[0].start: expected 2 values, got 3");
  EXPECT_EQ(error("{plan_id: -1}"), "plan_id: expected an unsigned integer, got '-1'");
  EXPECT_EQ(error("{plan_id: 1.5}"), "plan_id: expected an unsigned integer, got '1.5'");
  EXPECT_EQ(error("{t_origin_s: fast}"), "t_origin_s: expected a number, got 'fast'");
  EXPECT_EQ(error("[1, 2]"), "sample: expected a mapping of trep::TrajectoryPlan's members");
  EXPECT_EQ(error("{name: x").rfind("invalid YAML/JSON", 0), 0u);
  // A nested sequence of structures encodes and decodes.
  const auto bytes = inspect::encode_yaml(plan, "{name: p, segments: [{kind: SEGMENT_ARC, radius_m: 0.07}, {}]}");
  std::vector<inspect::Field> fields;
  inspect::DynamicDecoder(plan).decode(bytes.data(), bytes.size(), fields);
  bool arc = false, radius = false;
  for (const auto& f : fields) {
    arc |= f.name == "segments[0].kind" && f.text == "SEGMENT_ARC";
    radius |= f.name == "segments[0].radius_m" && f.text == "0.070000000000000007";
  }
  EXPECT_TRUE(arc && radius);
  const std::string described = inspect::describe_type(plan);
  EXPECT_NE(described.find("  segments: sequence<struct "), std::string::npos) << described;
  EXPECT_NE(described.find("{SEGMENT_HOLD, SEGMENT_LINE, SEGMENT_ARC}"), std::string::npos) << described;
}

TEST(Peers, OnlyTheCatalogsReadersOfATopicAreAwaitedByName) {
  const std::vector<std::string> peers = {"trep_launch", "trep_trajectory", "trep_controller", "trep_plant_sim", "trep_logger"};
  // The state's readers among the peers: controller, trajectory, logger; a tool's reader stands in for none.
  EXPECT_EQ(trep::dds::peers_not_matched(topics::kPlantState, peers, {"trep_controller", "trep-topic", ""}),
            (std::vector<std::string>{"trep_trajectory", "trep_logger"}));
  EXPECT_TRUE(trep::dds::peers_not_matched(topics::kPlantState, peers, {"trep_logger", "trep_trajectory", "trep_controller"}).empty());
  EXPECT_EQ(trep::dds::peers_not_matched(topics::kDiagnostics, peers, {"trep_logger"}), (std::vector<std::string>{"trep_launch"}));
  EXPECT_TRUE(trep::dds::peers_not_matched(topics::kCommand, {}, {}).empty());
}

TEST(Peers, ListsParseAndBadOnesNameTheFlag) {
  EXPECT_EQ(trep::dds::parse_peers("trep_logger,trep_launch", "--peers"), (std::vector<std::string>{"trep_logger", "trep_launch"}));
  EXPECT_TRUE(trep::dds::parse_peers("", "--peers").empty());
  try {
    trep::dds::parse_peers("a,", "--peers");
    FAIL() << "a trailing comma is an empty name";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--peers: an empty name in 'a,'");
  }
  EXPECT_THROW(trep::dds::parse_peers("a,a", "--peers"), std::invalid_argument);
}
