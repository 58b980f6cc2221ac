#include "observer.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/TypeObjectFactory.h>
#include <fmt/format.h>

#include <stdexcept>

#include "trep/components/dds.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/inspect/decode.hpp"

namespace trep::topic_tool {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
namespace xt = eprosima::fastrtps::types;
using eprosima::fastrtps::types::ReturnCode_t;

std::string graph_text(const std::vector<std::string>& partitions) {
  if (partitions.empty()) return "(default partition)";
  std::string out;
  for (const std::string& p : partitions) {
    if (!out.empty()) out += ",";
    out += p.rfind("trep.", 0) == 0 && p.size() > 5 ? p.substr(5) : "partition " + p;
  }
  return out;
}

bool in_graph(const std::vector<std::string>& partitions, const std::string& graph) {
  for (const std::string& p : partitions)
    if (p == "trep." + graph) return true;
  return false;
}

std::string prefix_text(const rtps::GuidPrefix_t& prefix) {
  std::string out;
  for (std::size_t i = 0; i < rtps::GuidPrefix_t::size; ++i) {
    if (i > 0 && i % 4 == 0) out += '.';
    out += fmt::format("{:02x}", prefix.value[i]);
  }
  return out;
}

namespace {

const char* durability_name(fdds::DurabilityQosPolicyKind kind) {
  switch (kind) {
    case fdds::VOLATILE_DURABILITY_QOS: return "VOLATILE";
    case fdds::TRANSIENT_LOCAL_DURABILITY_QOS: return "TRANSIENT_LOCAL";
    case fdds::TRANSIENT_DURABILITY_QOS: return "TRANSIENT";
    default: return "PERSISTENT";
  }
}

template <class ProxyData, class Qos>
EndpointInfo endpoint_of(const ProxyData& data, const Qos& qos, bool is_writer) {
  EndpointInfo e;
  e.is_writer = is_writer;
  e.guid = data.guid();
  e.topic = data.topicName().to_string();
  e.type_name = data.typeName().to_string();
  for (const std::string& name : qos.m_partition.names()) e.partitions.push_back(name);
  e.reliable = qos.m_reliability.kind == fdds::RELIABLE_RELIABILITY_QOS;
  e.durability = durability_name(qos.m_durability.kind);
  e.keyed = data.topicKind() == rtps::WITH_KEY;
  e.type_information = data.has_type_information() && data.type_information().assigned();
  e.type_object = data.has_type() && data.type().m_type_object._d() != 0;
  if (e.type_object && data.has_type_id()) {
    // Built from the announcement alone; a member type it references must be known to the
    // factory (our own types are, or an earlier announcement added it): else there is none.
    try {
      e.announced_type = xt::TypeObjectFactory::get_instance()->build_dynamic_type(
          e.type_name, &data.type_id().m_type_identifier, &data.type().m_type_object);
    } catch (const std::exception&) {
      e.announced_type = xt::DynamicType_ptr();
    }
  }
  return e;
}

}  // namespace

Observer::Observer(int domain, const std::string& qos_file, const std::vector<std::string>& partitions,
                   const std::string& security_dir, const std::string& identity)
    : last_change_(std::chrono::steady_clock::now()) {
  inspect::compiled_type("trep::PlantState");  // registers our TypeObjects before discovery adds any
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    fdds::Log::Flush();
    throw std::invalid_argument(fmt::format("{}: cannot load the Fast DDS QoS profiles", qos_file));
  }
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("trep_participant", qos) != ReturnCode_t::RETCODE_OK)
    throw std::invalid_argument(fmt::format("{}: no participant profile 'trep_participant'", qos_file));
  qos.name("trep_topic");
  discovery_server_ = dds::use_discovery_and_security(qos, true, security_dir, identity) == dds::SplitDiscovery::server;
  participant_ = factory->create_participant(domain, qos, this, fdds::StatusMask::none());
  if (participant_ == nullptr) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("cannot create a DDS participant on domain {}{}", domain,
                                         security_dir.empty() ? "" : " (Fast DDS refused the DDS Security set-up of identity '" +
                                                                         identity + "')"));
  }
  fdds::PublisherQos publisher_qos = fdds::PUBLISHER_QOS_DEFAULT;
  fdds::SubscriberQos subscriber_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  for (const std::string& p : partitions) {
    publisher_qos.partition().push_back(p.c_str());
    subscriber_qos.partition().push_back(p.c_str());
  }
  publisher_ = participant_->create_publisher(publisher_qos);
  subscriber_ = participant_->create_subscriber(subscriber_qos);
  if (publisher_ == nullptr || subscriber_ == nullptr) throw std::runtime_error("cannot create a publisher or subscriber");
}

Observer::~Observer() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  fdds::Log::Flush();
}

void Observer::changed() {
  last_change_ = std::chrono::steady_clock::now();
  changed_cv_.notify_all();
}

void Observer::on_participant_discovery(fdds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) {
  using Status = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  std::lock_guard<std::mutex> lock(mutex_);
  const rtps::GuidPrefix_t& prefix = info.info.m_guid.guidPrefix;
  if (info.status == Status::DISCOVERED_PARTICIPANT || info.status == Status::CHANGED_QOS_PARTICIPANT) {
    ParticipantInfo p;
    p.name = info.info.m_participantName.to_string();
    for (auto it = info.info.m_properties.begin(); it != info.info.m_properties.end(); ++it) {
      const std::string key = it->first(), value = it->second();
      if (key == "fastdds.physical_data.host") p.host = value;
      else if (key == "fastdds.physical_data.user") p.user = value;
      else if (key == "fastdds.physical_data.process") p.process = value;
      else if (key == "trep.graph") p.graph = value;
    }
    participants_[prefix] = p;
  } else {
    participants_.erase(prefix);
    for (auto it = endpoints_.begin(); it != endpoints_.end();)
      it = it->first.guidPrefix == prefix ? endpoints_.erase(it) : std::next(it);
  }
  changed();
}

void Observer::on_publisher_discovery(fdds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) {
  using Status = rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
  EndpointInfo e;
  const bool gone = info.status == Status::REMOVED_WRITER;
  if (!gone) e = endpoint_of(info.info, info.info.m_qos, true);
  std::lock_guard<std::mutex> lock(mutex_);
  if (gone) endpoints_.erase(info.info.guid());
  else endpoints_[e.guid] = e;
  changed();
}

void Observer::on_subscriber_discovery(fdds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) {
  using Status = rtps::ReaderDiscoveryInfo::DISCOVERY_STATUS;
  EndpointInfo e;
  const bool gone = info.status == Status::REMOVED_READER;
  if (!gone) e = endpoint_of(info.info, info.info.m_qos, false);
  std::lock_guard<std::mutex> lock(mutex_);
  if (gone) endpoints_.erase(info.info.guid());
  else endpoints_[e.guid] = e;
  changed();
}

void Observer::on_type_discovery(fdds::DomainParticipant*, const rtps::SampleIdentity&,
                                 const eprosima::fastrtps::string_255& topic, const xt::TypeIdentifier*,
                                 const xt::TypeObject*, xt::DynamicType_ptr dyn_type) {
  if (!dyn_type) return;
  std::lock_guard<std::mutex> lock(mutex_);
  discovered_types_[topic.to_string()] = dyn_type;
  changed();
}

std::map<rtps::GuidPrefix_t, ParticipantInfo> Observer::participants() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return participants_;
}

std::vector<EndpointInfo> Observer::endpoints() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<EndpointInfo> out;
  const rtps::GuidPrefix_t own = participant_ != nullptr ? participant_->guid().guidPrefix : rtps::GuidPrefix_t();
  for (const auto& [guid, e] : endpoints_) {
    if (guid.guidPrefix == own) continue;
    out.push_back(e);
    // A type learnt through on_type_discovery when the announcement alone did not build one.
    if (!out.back().announced_type && out.back().is_writer) {
      const auto t = discovered_types_.find(e.topic);
      if (t != discovered_types_.end() && t->second->get_name() == e.type_name) out.back().announced_type = t->second;
    }
  }
  return out;
}

ParticipantInfo Observer::participant_of(const rtps::GUID_t& endpoint) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = participants_.find(endpoint.guidPrefix);
  return it == participants_.end() ? ParticipantInfo{} : it->second;
}

bool Observer::writer(const rtps::GUID_t& guid, EndpointInfo& out) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = endpoints_.find(guid);
  if (it == endpoints_.end()) return false;
  out = it->second;
  return true;
}

bool Observer::wait_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (Shutdown::requested() || std::chrono::steady_clock::now() >= deadline) return done();
    std::unique_lock<std::mutex> lock(mutex_);
    changed_cv_.wait_for(lock, std::chrono::milliseconds(50));
  }
  return true;
}

void Observer::settle(std::chrono::milliseconds at_least, std::chrono::milliseconds quiet,
                      std::chrono::milliseconds timeout) const {
  const auto start = std::chrono::steady_clock::now();
  while (!Shutdown::requested()) {
    const auto now = std::chrono::steady_clock::now();
    if (now - start >= timeout) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // Complete when quiet, and every participant discovered so far has shown its endpoints
      // (a busy participant answers discovery late, and all at once).
      bool all_shown = true;
      for (const auto& [prefix, p] : participants_) {
        const auto first = endpoints_.lower_bound(rtps::GUID_t(prefix, rtps::EntityId_t()));
        if (first == endpoints_.end() || !(first->first.guidPrefix == prefix)) all_shown = false;
      }
      if (now - start >= at_least && now - last_change_ >= quiet && all_shown) return;
    }
    Shutdown::wait_for(std::chrono::milliseconds(20));
  }
}

}  // namespace trep::topic_tool
