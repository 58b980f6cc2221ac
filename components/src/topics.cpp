#include "trep/components/topics.hpp"

#include <foxglovePubSubTypes.h>
#include <trepPubSubTypes.h>

#include <algorithm>
#include <stdexcept>

namespace trep::topics {

namespace detail {
eprosima::fastdds::dds::TopicDataType* make_plant_state() { return new PlantStatePubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_joint_command() { return new JointCommandPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_controller_diagnostics() { return new ControllerDiagnosticsPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_trajectory_plan() { return new TrajectoryPlanPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_base_estimate() { return new BaseEstimatePubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_bridge_status() { return new BridgeStatusPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_estop() { return new EStopPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_process_status() { return new ProcessStatusPubSubType(); }
eprosima::fastdds::dds::TopicDataType* make_scene_update() { return new foxglove::SceneUpdatePubSubType(); }
}  // namespace detail

const std::vector<const Topic*>& all() {
  static const std::vector<const Topic*> topics = {&kPlantState,   &kCommand,       &kDiagnostics, &kTrajectory,
                                                   &kBaseEstimate, &kBridgeStatus, &kBridgeEstop, &kLifecycle,    &kScene};
  return topics;
}

const Topic* find(const std::string& name) {
  for (const Topic* t : all())
    if (name == t->name) return t;
  return nullptr;
}

const Topic* find_by_type(const std::string& type_name) {
  for (const Topic* t : all())
    if (type_name == t->type_name) return t;
  return nullptr;
}

namespace {
// `list` is "a, b, c".
bool listed(const char* list, const std::string& name) {
  const std::string text = list;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(", ", start), text.size());
    if (text.compare(start, end - start, name) == 0) return true;
    start = end + 2;
  }
  return false;
}
}  // namespace

// "trep_launch@robot" (one of a split graph's launchers) is listed as trep_launch.
bool read_by(const Topic& topic, const std::string& process) {
  return listed(topic.read_by, process.substr(0, process.find('@')));
}
bool written_by(const Topic& topic, const std::string& process) {
  return listed(topic.written_by, process.substr(0, process.find('@')));
}

LoopTransport parse_loop_transport(const std::string& name) {
  if (name == "reliable") return LoopTransport::Reliable;
  if (name == "best_effort") return LoopTransport::BestEffort;
  throw std::invalid_argument("unknown lockstep transport '" + name + "' (known: reliable, best_effort)");
}

const char* loop_transport_name(LoopTransport transport) {
  return transport == LoopTransport::Reliable ? "reliable" : "best_effort";
}

const char* loop_reader_profile(LoopTransport transport) {
  return transport == LoopTransport::Reliable ? dds::kStreamReaderProfile : dds::kStreamBestEffortReaderProfile;
}

const char* role_name(Role role) { return role == Role::Stream ? "stream" : "latched"; }

}  // namespace trep::topics
