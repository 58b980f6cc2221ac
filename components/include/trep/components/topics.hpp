#pragma once
// The topic catalog: every trep topic of shared/docs/interfaces.md with its DDS type, its QoS
// profiles (deploy/qos.xml), its role and who writes and reads it. Processes, the logger's default
// topic list and trep-topic take names, types and profiles from here. No DDS header is needed to
// read the table; a topic's type support comes from its factory (topics.cpp holds the generated types).
#include <string>
#include <vector>

namespace eprosima::fastdds::dds {
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace trep {

namespace dds {
// QoS profile names in deploy/qos.xml.
inline constexpr const char* kStreamWriterProfile = "stream_writer";
inline constexpr const char* kStreamReaderProfile = "stream_reader";
inline constexpr const char* kStreamBestEffortReaderProfile = "stream_reader_best_effort";
inline constexpr const char* kLatchedWriterProfile = "latched_writer";
inline constexpr const char* kLatchedReaderProfile = "latched_reader";
inline constexpr const char* kStatusReaderProfile = "status_reader";  // latched, one writer per process: keep all
inline constexpr const char* kStatusWriterProfile = "status_writer";  // latched, asynchronous
}  // namespace dds

namespace topics {

enum class Role {
  Stream,   // one sample per period (or per event), every sample to every reader: reliable, volatile, keep all
  Latched,  // the newest sample reaches late joiners: reliable, transient local, keep last 1
};

struct Topic {
  const char* name;                // DDS topic name
  const char* type_name;           // scoped IDL name, the registered DDS type name
  Role role;
  const char* writer_profile;
  const char* reader_profile;
  const char* written_by;          // processes (interfaces.md)
  const char* read_by;
  bool moves_robot;                // a sample written here acts on the robot: tools refuse it unless forced
  // A new type support of the compiled type (the caller owns it; hand it to a TypeSupport).
  eprosima::fastdds::dds::TopicDataType* (*make_type_support)();
};

namespace detail {
eprosima::fastdds::dds::TopicDataType* make_plant_state();
eprosima::fastdds::dds::TopicDataType* make_joint_command();
eprosima::fastdds::dds::TopicDataType* make_controller_diagnostics();
eprosima::fastdds::dds::TopicDataType* make_trajectory_plan();
eprosima::fastdds::dds::TopicDataType* make_base_estimate();
eprosima::fastdds::dds::TopicDataType* make_bridge_status();
eprosima::fastdds::dds::TopicDataType* make_estop();
eprosima::fastdds::dds::TopicDataType* make_process_status();
eprosima::fastdds::dds::TopicDataType* make_scene_update();
}  // namespace detail

inline constexpr Topic kPlantState{"trep/plant/state", "trep::PlantState", Role::Stream,
                                   dds::kStreamWriterProfile, dds::kStreamReaderProfile,
                                   "trep_plant_sim, trep_hw_bridge", "trep_controller, trep_trajectory, trep_logger, trep_live_view, trep_scene",
                                   true, detail::make_plant_state};
inline constexpr Topic kCommand{"trep/controller/command", "trep::JointCommand", Role::Stream,
                                dds::kStreamWriterProfile, dds::kStreamReaderProfile,
                                "trep_controller", "trep_plant_sim, trep_hw_bridge, trep_logger, trep_live_view",
                                true, detail::make_joint_command};
inline constexpr Topic kDiagnostics{"trep/controller/diagnostics", "trep::ControllerDiagnostics", Role::Stream,
                                    dds::kStreamWriterProfile, dds::kStreamReaderProfile,
                                    "trep_controller", "trep_launch, trep_logger, trep_live_view, tools",
                                    false, detail::make_controller_diagnostics};
inline constexpr Topic kTrajectory{"trep/trajectory", "trep::TrajectoryPlan", Role::Latched,
                                   dds::kLatchedWriterProfile, dds::kLatchedReaderProfile,
                                   "trep_trajectory", "trep_controller, trep_plant_sim, trep_hw_bridge, trep_launch, trep_logger, trep_live_view, trep_scene",
                                   false, detail::make_trajectory_plan};
inline constexpr Topic kBaseEstimate{"trep/controller/base_estimate", "trep::BaseEstimate", Role::Stream,
                                     dds::kStreamWriterProfile, dds::kStreamReaderProfile,
                                     "trep_controller", "trep_logger, trep_live_view, tools",
                                     false, detail::make_base_estimate};
inline constexpr Topic kBridgeStatus{"trep/bridge/status", "trep::BridgeStatus", Role::Latched,
                                     dds::kLatchedWriterProfile, dds::kLatchedReaderProfile,
                                     "trep_hw_bridge", "trep_launch, trep_logger, trep_live_view, tools",
                                     false, detail::make_bridge_status};
inline constexpr Topic kBridgeEstop{"trep/bridge/estop", "trep::EStop", Role::Latched,
                                    dds::kLatchedWriterProfile, dds::kLatchedReaderProfile,
                                    "tools, trep_launch", "trep_hw_bridge, trep_logger, trep_live_view",
                                    false, detail::make_estop};
inline constexpr Topic kLifecycle{"trep/lifecycle", "trep::ProcessStatus", Role::Latched,
                                  dds::kStatusWriterProfile, dds::kStatusReaderProfile,
                                  "every process of the graph", "trep_launch, trep_logger, trep_live_view, tools",
                                  false, detail::make_process_status};
// The robot as a 3D scene for Foxglove (tools/scene): Foxglove's own schema (idl/foxglove/), one
// update per N plant states; trep_scene reads the state best-effort, so it never holds up the loop.
inline constexpr Topic kScene{"trep/viz/scene", "foxglove::SceneUpdate", Role::Stream,
                              dds::kStreamWriterProfile, dds::kStreamReaderProfile,
                              "trep_scene", "trep_logger, trep_live_view",
                              false, detail::make_scene_update};

// How the lockstep loop's own readers take their samples (the controller's of trep/plant/state,
// the plant's of trep/controller/command; deploy key lockstep_transport). The writers stay
// reliable, so the logger and the launcher (reliable readers) still get every sample; on the
// best-effort loop the plant resends a state whose answer did not come, and the controller
// answers a repeated seq with the same command (resend by seq, driver.hpp).
enum class LoopTransport { Reliable, BestEffort };
// Throws std::invalid_argument naming the known transports.
LoopTransport parse_loop_transport(const std::string& name);
const char* loop_transport_name(LoopTransport transport);
// The reader profile of the loop's readers for `transport`.
const char* loop_reader_profile(LoopTransport transport);

// Every topic above, in that order.
const std::vector<const Topic*>& all();
// The catalog's topic named `name`, or nullptr.
const Topic* find(const std::string& name);
// The first catalog topic of type `type_name` (scoped, e.g. trep::PlantState), or nullptr.
const Topic* find_by_type(const std::string& type_name);
// "stream" or "latched".
const char* role_name(Role role);
// Whether the catalog lists `process` (a participant name, e.g. trep_logger; "trep_launch@robot"
// counts as trep_launch) among the topic's readers / writers.
bool read_by(const Topic& topic, const std::string& process);
bool written_by(const Topic& topic, const std::string& process);

}  // namespace topics

namespace dds {
// Topic names of shared/docs/interfaces.md (the catalog's, under their older names).
inline constexpr const char* kPlantStateTopic = topics::kPlantState.name;
inline constexpr const char* kCommandTopic = topics::kCommand.name;
inline constexpr const char* kDiagnosticsTopic = topics::kDiagnostics.name;
inline constexpr const char* kTrajectoryTopic = topics::kTrajectory.name;
inline constexpr const char* kBaseEstimateTopic = topics::kBaseEstimate.name;
inline constexpr const char* kBridgeStatusTopic = topics::kBridgeStatus.name;
inline constexpr const char* kBridgeEstopTopic = topics::kBridgeEstop.name;
inline constexpr const char* kLifecycleTopic = topics::kLifecycle.name;
inline constexpr const char* kSceneTopic = topics::kScene.name;
}  // namespace dds

}  // namespace trep
