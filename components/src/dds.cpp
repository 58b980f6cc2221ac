#include "trep/components/dds.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <foxgloveTypeObject.h>
#include <trepTypeObject.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "trep/components/command_line.hpp"
#include "trep/components/paths.hpp"
#include "trep/components/security.hpp"
#include "trep/components/shutdown.hpp"

namespace trep::dds {

using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastrtps::types::ReturnCode_t;
namespace fdds = eprosima::fastdds::dds;

namespace {
std::atomic<std::uint64_t> listener_exception_count{0};
}  // namespace

void report_listener_exception(const std::string& topic, const char* what) {
  ++listener_exception_count;
  spdlog::error("{}: a sample's handling failed, stopping: {}", topic, what);
  Shutdown::request();
}

std::uint64_t listener_exceptions() { return listener_exception_count.load(); }

namespace {
std::mutex decode_failures_mutex;
std::map<std::string, std::unique_ptr<DecodeFailures>>& decode_failures_by_topic() {
  static auto* by_topic = new std::map<std::string, std::unique_ptr<DecodeFailures>>();  // outlives every reader
  return *by_topic;
}
}  // namespace

DecodeFailures& DecodeFailures::of(const std::string& topic) {
  std::lock_guard<std::mutex> lock(decode_failures_mutex);
  auto& slot = decode_failures_by_topic()[topic];
  if (!slot) slot.reset(new DecodeFailures(topic));
  return *slot;
}

void DecodeFailures::add() {
  if (count_++ == 0) spdlog::warn("{}: a sample did not decode: dropped (counted from here on)", topic_);
}

std::string undecodable_note() {
  std::lock_guard<std::mutex> lock(decode_failures_mutex);
  std::string note;
  for (const auto& [topic, failures] : decode_failures_by_topic())
    if (failures->count() > 0) note += fmt::format("; {} samples of {} did not decode", failures->count(), topic);
  return note;
}

int domain_from_env(int fallback) {
  const char* text = std::getenv("TREP_DOMAIN");
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  // Fast DDS maps domain ids to UDP ports; 0..232 is the usable range with default port rules.
  if (*end != '\0' || value < 0 || value > 232)
    throw std::runtime_error(fmt::format("TREP_DOMAIN: expected a domain id in 0..232, got '{}'", text));
  return static_cast<int>(value);
}

std::string graph_from_env() {
  const char* text = std::getenv("TREP_GRAPH");
  if (text == nullptr || *text == '\0') return DdsOptions::kDefaultGraph;
  validate_graph_id(text, "TREP_GRAPH");
  return text;
}

std::string graph_id_problem(const std::string& graph) {
  const bool ok = !graph.empty() && graph.size() <= 64 && std::all_of(graph.begin(), graph.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
  return ok ? "" : fmt::format("expected a graph id of 1 to 64 letters, digits, '_', '.' or '-', got '{}'", graph);
}

void validate_graph_id(const std::string& graph, const std::string& what) {
  if (const std::string problem = graph_id_problem(graph); !problem.empty())
    throw std::invalid_argument(what + ": " + problem);
}

std::string graph_partition(const std::string& graph) { return "trep." + graph; }

namespace {
// SIMPLE discovery announced by unicast to `peers` (port 0: the well-known ports of the domain's
// participants), listened for on one unicast locator; `source` names the setting in errors.
void use_peer_discovery(fdds::DomainParticipantQos& qos, const eprosima::fastrtps::rtps::LocatorList_t& peers,
                        const std::string& source) {
  auto& builtin = qos.wire_protocol().builtin;
  // Participants only discover each other directly (SPDP relays no one): each must announce itself
  // to every participant id a host may run, or two beyond the range never meet (Fast DDS's default: 4).
  bool udp = false;
  for (const auto& transport : qos.transport().user_transports)
    if (auto* descriptor = dynamic_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(transport.get())) {
      descriptor->maxInitialPeersRange = std::max(descriptor->maxInitialPeersRange, kParticipantsPerHost);
      udp = true;
    }
  if (!udp || qos.transport().use_builtin_transports)
    throw std::runtime_error(fmt::format("{}: the QoS profile must give its own UDPv4 transport and no built-in ones "
                                         "(deploy/qos.xml and deploy/qos_multihost.xml do)",
                                         source));
  builtin.discovery_config.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE;
  builtin.initialPeersList = peers;
  // One unicast listening locator (any interface, this participant's well-known port) and no
  // multicast one: without it Fast DDS would listen on, and announce, the default multicast group.
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.push_back(eprosima::fastrtps::rtps::Locator_t());
}
}  // namespace

SplitDiscovery use_discovery_from_env(fdds::DomainParticipantQos& qos, bool sees_everything, bool secure) {
  const char* server_list = std::getenv("ROS_DISCOVERY_SERVER");
  const char* peer_list = std::getenv(kDiscoveryPeersVariable);
  const bool servers_set = server_list != nullptr && *server_list != '\0';
  const bool peers_set = peer_list != nullptr && *peer_list != '\0';
  if (servers_set && peers_set)
    throw std::runtime_error(fmt::format("ROS_DISCOVERY_SERVER and {} are both set: a split graph uses one or the other",
                                         kDiscoveryPeersVariable));
  auto& builtin = qos.wire_protocol().builtin;
  if (servers_set) {
    eprosima::fastdds::rtps::RemoteServerList_t servers;
    if (!eprosima::fastdds::rtps::load_environment_server_info(server_list, servers) || servers.empty())
      throw std::runtime_error(fmt::format("ROS_DISCOVERY_SERVER: expected ip:port[;ip:port...], got '{}'", server_list));
    builtin.discovery_config.discoveryProtocol = sees_everything ? eprosima::fastrtps::rtps::DiscoveryProtocol_t::SUPER_CLIENT
                                                                 : eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    builtin.discovery_config.m_DiscoveryServers = servers;
    return SplitDiscovery::server;
  }
  eprosima::fastrtps::rtps::LocatorList_t peers;
  auto add_peer = [&](const std::string& address) {
    eprosima::fastrtps::rtps::Locator_t peer;  // UDPv4
    eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, address);
    peers.push_back(peer);
  };
  if (!peers_set) {
    if (!secure) return SplitDiscovery::none;
    add_peer("127.0.0.1");
    use_peer_discovery(qos, peers, "a secure participant's discovery on this machine");
    return SplitDiscovery::secure_loopback;
  }
  std::string_view rest = peer_list;
  while (true) {
    const std::size_t end = rest.find(';');
    const std::string address(rest.substr(0, end));
    if (!is_ipv4_address(address))
      throw std::runtime_error(fmt::format("{}: expected IPv4 addresses separated by ';', got '{}'", kDiscoveryPeersVariable, peer_list));
    add_peer(address);
    if (end == std::string_view::npos) break;
    rest.remove_prefix(end + 1);
  }
  use_peer_discovery(qos, peers, kDiscoveryPeersVariable);
  return SplitDiscovery::peers;
}

SplitDiscovery use_discovery_and_security(fdds::DomainParticipantQos& qos, bool sees_everything,
                                          const std::string& security_dir, const std::string& identity) {
  const SplitDiscovery discovery = use_discovery_from_env(qos, sees_everything, !security_dir.empty());
  if (!security_dir.empty()) enable_security(qos, security_files(security_dir, identity), identity);
  return discovery;
}

std::string default_qos_file() {
  const char* text = std::getenv("TREP_QOS_FILE");
  if (text != nullptr && *text != '\0') return text;
  return source_path("deploy/qos.xml");
}

void MatchCounter::update(int current_count, int change, const fdds::InstanceHandle_t& remote) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    count_ = current_count;
    if (change > 0) {
      remotes_.push_back(remote);
    } else if (change < 0) {
      const auto it = std::find(remotes_.begin(), remotes_.end(), remote);
      if (it != remotes_.end()) remotes_.erase(it);
    }
  }
  changed_.notify_all();
}

std::vector<fdds::InstanceHandle_t> MatchCounter::remotes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return remotes_;
}

std::vector<std::string> peers_not_matched(const topics::Topic& topic, const std::vector<std::string>& peers,
                                           const std::vector<std::string>& matched) {
  std::vector<std::string> missing;
  for (const std::string& peer : peers)
    if (topics::read_by(topic, peer) && std::find(matched.begin(), matched.end(), peer) == matched.end())
      missing.push_back(peer);
  return missing;
}

std::vector<std::string> parse_peers(const std::string& list, const std::string& what) {
  std::vector<std::string> names;
  std::size_t start = 0;
  while (!list.empty() && start <= list.size()) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, end - start);
    if (name.empty()) throw std::invalid_argument(what + ": an empty name in '" + list + "'");
    if (std::find(names.begin(), names.end(), name) != names.end())
      throw std::invalid_argument(what + ": '" + name + "' is listed twice");
    names.push_back(name);
    start = end + 1;
  }
  return names;
}

bool MatchCounter::wait_for(int at_least, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mutex_);
  return changed_.wait_for(lock, timeout, [&] { return count_.load() >= at_least; });
}

namespace {

// One thread at a time creates DDS entities (participants, topics, readers, writers) in a process.
// A composed deployment's components start side by side in threads of one process; one of ~100
// composed starts measured here crashed (SIGSEGV) while the components set up, not reproduced
// since. Fast DDS 2.9's type registry (TypeObjectFactory) and participant set-up are the suspects;
// serializing their creation costs a single-component process nothing. Recursive: a participant's
// constructor creates its publisher and subscriber, a reader's creation its topic.
std::recursive_mutex& setup_mutex() {
  static std::recursive_mutex mutex;
  return mutex;
}

// Profiles are loaded once per process; loading the same file twice would be refused.
void load_profiles(const std::string& qos_file) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(qos_file)) return;
  if (DomainParticipantFactory::get_instance()->load_XML_profiles_file(qos_file) != ReturnCode_t::RETCODE_OK) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("{}: cannot load the Fast DDS QoS profiles", qos_file));
  }
  loaded.insert(qos_file);
  // Fast DDS's own log shows errors only; TREP_FASTDDS_WARNINGS=1 adds its warnings (discovery,
  // security handshakes) when a graph does not come together.
  if (const char* warnings = std::getenv("TREP_FASTDDS_WARNINGS"); warnings != nullptr && std::string(warnings) == "1")
    fdds::Log::SetVerbosity(fdds::Log::Warning);
  // Type information is announced only if registered before the first writer exists.
  registertrepTypes();
  registerfoxgloveTypes();
}

}  // namespace

void register_idl_types() {
  std::lock_guard<std::recursive_mutex> setup(setup_mutex());
  registertrepTypes();
  registerfoxgloveTypes();
}

// Names and graphs of the discovered participants, by GUID prefix.
// At debug level it traces each step of discovery (and of authentication), so that a pair that
// never matches shows where it stopped.
class Participant::Discovery : public fdds::DomainParticipantListener {
 public:
  Discovery(std::string name, std::string graph) : name_(std::move(name)), graph_(std::move(graph)) {}
  void on_participant_discovery(fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    std::lock_guard<std::mutex> lock(mutex_);
    const auto& prefix = info.info.m_guid.guidPrefix;
    if (info.status != Status::CHANGED_QOS_PARTICIPANT)
      spdlog::debug("{}: participant {} ({}) {}", name_, info.info.m_participantName.to_string(), guid_text(prefix),
                    participant_status_name(info.status));
    if (info.status == Status::DISCOVERED_PARTICIPANT || info.status == Status::CHANGED_QOS_PARTICIPANT) {
      Peer peer{info.info.m_participantName.to_string(), ""};
      for (auto it = info.info.m_properties.begin(); it != info.info.m_properties.end(); ++it)
        if (it->first() == kGraphProperty) peer.graph = it->second();
      peers_[prefix] = peer;
    } else {
      peers_.erase(prefix);
    }
  }
  // Participants of that name in this participant's graph: with two graphs on one domain, the
  // other graph's namesake says nothing about ours.
  int count_in_graph(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return static_cast<int>(std::count_if(peers_.begin(), peers_.end(), [&](const auto& entry) {
      return entry.second.name == name && entry.second.graph == graph_;
    }));
  }
  std::string name_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = peers_.find(prefix);
    return it == peers_.end() ? std::string() : it->second.name;
  }
  void onParticipantAuthentication(fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHENTICATION_STATUS;
    spdlog::debug("{}: participant {} {}", name_, guid_text(info.guid.guidPrefix),
                  info.status == Status::AUTHORIZED_PARTICIPANT ? "authenticated" : "refused authentication");
  }
  void on_publisher_discovery(fdds::DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
    if (info.status == Status::DISCOVERED_WRITER || info.status == Status::REMOVED_WRITER)
      trace_endpoint("writer", info.info.guid(), info.info.topicName().to_string(), info.status == Status::DISCOVERED_WRITER);
  }
  void on_subscriber_discovery(fdds::DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ReaderDiscoveryInfo::DISCOVERY_STATUS;
    if (info.status == Status::DISCOVERED_READER || info.status == Status::REMOVED_READER)
      trace_endpoint("reader", info.info.guid(), info.info.topicName().to_string(), info.status == Status::DISCOVERED_READER);
  }

 private:
  struct Peer {
    std::string name, graph;
  };
  static std::string guid_text(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
    std::ostringstream text;
    text << prefix;
    return text.str();
  }
  static const char* participant_status_name(eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS status) {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    switch (status) {
      case Status::DISCOVERED_PARTICIPANT: return "discovered";
      case Status::REMOVED_PARTICIPANT: return "removed";
      case Status::DROPPED_PARTICIPANT: return "dropped (lease expired)";
      default: return "changed";
    }
  }
  void trace_endpoint(const char* kind, const eprosima::fastrtps::rtps::GUID_t& guid, const std::string& topic, bool discovered) {
    if (!spdlog::should_log(spdlog::level::debug)) return;
    std::string owner = name_of(guid.guidPrefix);
    if (owner.empty()) owner = guid_text(guid.guidPrefix);
    spdlog::debug("{}: {}'s {} of {} {}", name_, owner, kind, topic, discovered ? "discovered" : "removed");
  }
  const std::string name_;
  const std::string graph_;
  mutable std::mutex mutex_;
  std::map<eprosima::fastrtps::rtps::GuidPrefix_t, Peer> peers_;
};

std::chrono::steady_clock::time_point exit_acknowledgment_deadline(std::chrono::milliseconds budget) {
  static const std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::now() + budget;
  return deadline;
}

std::string Participant::participant_name_of(const fdds::InstanceHandle_t& writer) const {
  return discovery_->name_of(eprosima::fastrtps::rtps::iHandle2GUID(writer).guidPrefix);
}

int Participant::participants_in_graph(const std::string& name) const { return discovery_->count_in_graph(name); }

std::vector<std::string> Participant::participant_names_of(const std::vector<fdds::InstanceHandle_t>& endpoints) const {
  std::vector<std::string> names;
  for (const fdds::InstanceHandle_t& e : endpoints) names.push_back(participant_name_of(e));
  return names;
}

Participant::Participant(const std::string& name, const DdsOptions& options)
    : name_(name), discovery_(std::make_unique<Discovery>(name, options.graph)) {
  std::lock_guard<std::recursive_mutex> setup(setup_mutex());
  load_profiles(options.qos_file);
  auto* factory = DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("trep_participant", qos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(fmt::format("{}: no participant profile 'trep_participant'", options.qos_file));
  validate_graph_id(options.graph, "graph");
  qos.name(name);
  qos.properties().properties().emplace_back(kGraphProperty, options.graph, true);
  if (!options.security_dir.empty()) identity_ = options.identity.empty() ? name : options.identity;
  discovery_server_ = use_discovery_and_security(qos, false, options.security_dir, identity_) == SplitDiscovery::server;
  // No status but discovery goes to the listener: data callbacks stay with the readers.
  participant_ = factory->create_participant(options.domain_id, qos, discovery_.get(), fdds::StatusMask::none());
  if (participant_ == nullptr) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("cannot create DDS participant '{}' on domain {}{}", name, options.domain_id,
                                         identity_.empty() ? "" : fmt::format(" with DDS Security identity '{}' of {} "
                                                                              "(Fast DDS refused its security set-up)",
                                                                              identity_, options.security_dir)));
  }
  fdds::PublisherQos publisher_qos = fdds::PUBLISHER_QOS_DEFAULT;
  publisher_qos.partition().push_back(graph_partition(options.graph).c_str());
  fdds::SubscriberQos subscriber_qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  subscriber_qos.partition().push_back(graph_partition(options.graph).c_str());
  publisher_ = participant_->create_publisher(publisher_qos);
  subscriber_ = participant_->create_subscriber(subscriber_qos);
  if (publisher_ == nullptr || subscriber_ == nullptr)
    throw std::runtime_error(fmt::format("cannot create publisher/subscriber for '{}'", name));
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
  fdds::Log::Flush();
}

fdds::Topic* Participant::topic(const std::string& name, fdds::TypeSupport& type) {
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  // Fast DDS 2.9's TypeInformation (PID 0x75) is not XTypes 1.3's, so other vendors (Cyclone) drop
  // our endpoints: announce only the TypeObject (PID 0x72), from which trep-topic decodes.
  type->auto_fill_type_information(false);
  // Fast DDS 2.9.1's fast-discovery-server crashes (SIGSEGV in TypeObjectFactory) on the first
  // TypeObject with a sequence that a client announces: with a discovery server, types are named only.
  if (discovery_server_) type->auto_fill_type_object(false);
  if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK &&
      participant_->find_type(type.get_type_name()).empty())
    throw std::runtime_error(fmt::format("cannot register type {}", type.get_type_name()));
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw std::runtime_error(fmt::format("cannot create topic {}", name));
  topics_.emplace(name, t);
  return t;
}

std::string Participant::denied_by_security(const std::string& action) const {
  if (identity_.empty()) return "";
  return fmt::format(": DDS Security: identity '{}' has no grant to {} it in this graph's partition", identity_, action);
}

fdds::DataWriter* Participant::create_writer(const std::string& topic_name, fdds::TypeSupport type,
                                             const std::string& profile, fdds::DataWriterListener* listener) {
  std::lock_guard<std::recursive_mutex> setup(setup_mutex());
  fdds::DataWriter* w = publisher_->create_datawriter_with_profile(topic(topic_name, type), profile, listener);
  if (w == nullptr) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("cannot create writer on {} with QoS profile '{}'{}", topic_name, profile,
                                         denied_by_security("publish")));
  }
  return w;
}

fdds::DataReader* Participant::create_reader(const std::string& topic_name, fdds::TypeSupport type,
                                             const std::string& profile, fdds::DataReaderListener* listener) {
  std::lock_guard<std::recursive_mutex> setup(setup_mutex());
  fdds::DataReader* r = subscriber_->create_datareader_with_profile(topic(topic_name, type), profile, listener);
  if (r == nullptr) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("cannot create reader on {} with QoS profile '{}'{}", topic_name, profile,
                                         denied_by_security("subscribe")));
  }
  return r;
}

fdds::DataReaderQos Participant::reader_qos(const std::string& profile) const {
  fdds::DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(fmt::format("no data reader QoS profile '{}'", profile));
  return qos;
}

void Participant::delete_writer(fdds::DataWriter* writer) {
  if (writer != nullptr) publisher_->delete_datawriter(writer);
}

void Participant::delete_reader(fdds::DataReader* reader) {
  if (reader != nullptr) subscriber_->delete_datareader(reader);
}

}  // namespace trep::dds
