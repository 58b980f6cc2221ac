#pragma once
// A passive participant for trep-topic: it learns the domain's participants, writers and readers
// (with their QoS, partitions and any type description they announced) from Fast DDS's built-in
// discovery, and holds the publisher and subscriber, in the partitions it was given, of the raw
// readers and typed writers the subcommands create.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastrtps/types/DynamicTypePtr.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace trep::topic_tool {

struct ParticipantInfo {
  std::string name;
  std::string host, user, process;  // fastdds.physical_data.* properties, if announced
  std::string graph;                // the trep.graph property, if announced
};

struct EndpointInfo {
  bool is_writer = false;
  eprosima::fastrtps::rtps::GUID_t guid;
  std::string topic, type_name;
  std::vector<std::string> partitions;  // empty: the default partition
  bool reliable = false;
  std::string durability;               // VOLATILE, TRANSIENT_LOCAL, TRANSIENT, PERSISTENT
  bool keyed = false;
  bool type_information = false;        // announced an XTypes TypeInformation
  bool type_object = false;             // announced a TypeObject
  eprosima::fastrtps::types::DynamicType_ptr announced_type;  // built from that TypeObject
};

// "trep.X" -> "X"; another partition as it is; none: "(default partition)". Several, comma-separated.
std::string graph_text(const std::vector<std::string>& partitions);
// True if one of `partitions` is the DDS partition of `graph`.
bool in_graph(const std::vector<std::string>& partitions, const std::string& graph);
// "010f.a3c1.…" of a GUID prefix.
std::string prefix_text(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix);

class Observer : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  // `partitions`: of this participant's publisher and subscriber. With `security_dir` (DDS
  // Security), it joins as `identity` and sees only what that identity's grants allow.
  Observer(int domain, const std::string& qos_file, const std::vector<std::string>& partitions,
           const std::string& security_dir = "", const std::string& identity = "trep_topic");
  ~Observer() override;
  Observer(const Observer&) = delete;
  Observer& operator=(const Observer&) = delete;

  eprosima::fastdds::dds::DomainParticipant* participant() { return participant_; }
  // Joined through a Discovery Server (ROS_DISCOVERY_SERVER): announce types by name only, as dds.cpp's topic().
  bool uses_discovery_server() const { return discovery_server_; }
  eprosima::fastdds::dds::Publisher* publisher() { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() { return subscriber_; }

  std::map<eprosima::fastrtps::rtps::GuidPrefix_t, ParticipantInfo> participants() const;
  std::vector<EndpointInfo> endpoints() const;
  ParticipantInfo participant_of(const eprosima::fastrtps::rtps::GUID_t& endpoint) const;
  // The discovered writer of `guid`; false if unknown.
  bool writer(const eprosima::fastrtps::rtps::GUID_t& guid, EndpointInfo& out) const;

  // Waits until `done()` holds (checked on every discovery event and every 50 ms), `timeout`
  // passes or shutdown is requested; returns done().
  bool wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) const;
  // Gathers discovery for at least `at_least`, then until nothing new arrived for `quiet`; at most `timeout`.
  void settle(std::chrono::milliseconds at_least, std::chrono::milliseconds quiet, std::chrono::milliseconds timeout) const;

 private:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  void on_publisher_discovery(eprosima::fastdds::dds::DomainParticipant*,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant*,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
  void on_type_discovery(eprosima::fastdds::dds::DomainParticipant*, const eprosima::fastrtps::rtps::SampleIdentity&,
                         const eprosima::fastrtps::string_255& topic, const eprosima::fastrtps::types::TypeIdentifier*,
                         const eprosima::fastrtps::types::TypeObject*,
                         eprosima::fastrtps::types::DynamicType_ptr dyn_type) override;
  void changed();  // call under mutex_

  mutable std::mutex mutex_;
  mutable std::condition_variable changed_cv_;
  std::chrono::steady_clock::time_point last_change_;
  std::map<eprosima::fastrtps::rtps::GuidPrefix_t, ParticipantInfo> participants_;
  std::map<eprosima::fastrtps::rtps::GUID_t, EndpointInfo> endpoints_;
  std::map<std::string, eprosima::fastrtps::types::DynamicType_ptr> discovered_types_;  // by topic
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  bool discovery_server_ = false;  // a Discovery Server's (super) client
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
};

}  // namespace trep::topic_tool
