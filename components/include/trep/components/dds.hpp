#pragma once
// Fast DDS at the edge of every process: a participant built from the QoS XML profile file,
// typed writers and readers, wait-for-match. Only adapters include this header.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "trep/components/topics.hpp"  // topic names and QoS profile names

namespace trep::dds {

struct DdsOptions {
  DdsOptions() = default;
  DdsOptions(int domain, std::string qos, std::string graph_id = kDefaultGraph)
      : domain_id(domain), qos_file(std::move(qos)), graph(std::move(graph_id)) {}

  int domain_id = 0;
  std::string qos_file;  // Fast DDS XML profiles; must define participant profile "trep_participant"
  // The graph this process belongs to: its endpoints are in the DDS partition graph_partition(graph),
  // so graphs sharing a domain never see each other.
  std::string graph = kDefaultGraph;
  // DDS Security: a directory made by deploy/security/make_security.sh, "" for none; the identity
  // (a role in it) is the participant's name unless set.
  std::string security_dir;
  std::string identity;
  static constexpr const char* kDefaultGraph = "default";
};

// TREP_DOMAIN if set (validated), else `fallback`; throws std::runtime_error on a bad value.
// Registers the IDL's types with Fast DDS's type registry (TypeObjectFactory), serialized with the
// creation of DDS entities in this process (a composed deployment's components set up side by side).
void register_idl_types();

int domain_from_env(int fallback = 0);
// TREP_GRAPH if set (validated), else "default".
std::string graph_from_env();
// "" for a valid graph id, else what is wrong with it.
std::string graph_id_problem(const std::string& graph);
// Throws std::invalid_argument naming `what` unless `graph` is 1..64 of [A-Za-z0-9_.-] (no
// partition wildcards, so one graph never matches another).
void validate_graph_id(const std::string& graph, const std::string& what);
// "trep.<graph>": the DDS partition of every publisher and subscriber of the graph.
std::string graph_partition(const std::string& graph);
// The participant property that announces the graph in discovery (for tools).
inline constexpr const char* kGraphProperty = "trep.graph";
// The controller's participant name: the plant obeys command writers of this participant only.
inline constexpr const char* kControllerParticipant = "trep_controller";
// A participant's discovery, from what its launcher sets (throws on a bad value, or both set):
// - ROS_DISCOVERY_SERVER (ip:port[;ip:port...]): the participant is a client of those Discovery
//   Servers instead of multicasting. A client hears only of the endpoints it matches;
//   `sees_everything` (a tool that lists the graph) makes it a super client, which hears of all.
// - TREP_DISCOVERY_PEERS (ip[;ip...], every host's address): SIMPLE discovery, announced by
//   unicast to those addresses' well-known ports; nothing multicast, nothing listened for on it.
// - neither, and `secure`: as TREP_DISCOVERY_PEERS=127.0.0.1 (secure_loopback). Fast DDS 2.9.1's
//   SecurityManager matches a new peer's built-in handshake endpoints through shared temporaries
//   without a lock (eProsima/Fast-DDS#3362 fixed it after 2.9.1): two discovery threads, the
//   multicast and the unicast one, authenticating two peers at once corrupt each other's, and that
//   pair's handshake never completes. One unicast discovery locator means one discovery thread.
// - neither: the profile's discovery (multicast on the machine).
enum class SplitDiscovery { none, server, peers, secure_loopback };
inline constexpr const char* kDiscoveryPeersVariable = "TREP_DISCOVERY_PEERS";
// With peers: the participant ids 0..N-1 of each address that a participant announces itself to
// (a host runs up to 10: its processes, the logger's two, the launcher, trep-topic).
inline constexpr std::uint32_t kParticipantsPerHost = 16;
SplitDiscovery use_discovery_from_env(eprosima::fastdds::dds::DomainParticipantQos& qos, bool sees_everything = false,
                                      bool secure = false);
// use_discovery_from_env and, with a security folder, DDS Security as `identity` (enable_security):
// set together, since a secure participant's discovery is not a plain one's.
SplitDiscovery use_discovery_and_security(eprosima::fastdds::dds::DomainParticipantQos& qos, bool sees_everything,
                                          const std::string& security_dir, const std::string& identity);
// TREP_QOS_FILE if set, else the repo's deploy/qos.xml.
std::string default_qos_file();

// Counts matched endpoints (and remembers which) and lets a thread wait for a number of them.
class MatchCounter {
 public:
  // From a matched status: the count now, and the remote endpoint that came (change > 0) or went.
  void update(int current_count, int change, const eprosima::fastdds::dds::InstanceHandle_t& remote);
  int count() const { return count_.load(); }
  bool wait_for(int at_least, std::chrono::milliseconds timeout) const;
  std::vector<eprosima::fastdds::dds::InstanceHandle_t> remotes() const;

 private:
  std::atomic<int> count_{0};
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::vector<eprosima::fastdds::dds::InstanceHandle_t> remotes_;
};

class Participant {
 public:
  Participant(const std::string& name, const DdsOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  eprosima::fastdds::dds::DataWriter* create_writer(const std::string& topic_name,
                                                    eprosima::fastdds::dds::TypeSupport type,
                                                    const std::string& profile,
                                                    eprosima::fastdds::dds::DataWriterListener* listener);
  eprosima::fastdds::dds::DataReader* create_reader(const std::string& topic_name,
                                                    eprosima::fastdds::dds::TypeSupport type,
                                                    const std::string& profile,
                                                    eprosima::fastdds::dds::DataReaderListener* listener);
  // The QoS a reader created with `profile` gets; throws if the profile does not exist.
  eprosima::fastdds::dds::DataReaderQos reader_qos(const std::string& profile) const;
  void delete_writer(eprosima::fastdds::dds::DataWriter* writer);
  void delete_reader(eprosima::fastdds::dds::DataReader* reader);
  eprosima::fastdds::dds::DomainParticipant* get() { return participant_; }
  const std::string& name() const { return name_; }  // as announced in discovery, e.g. trep_controller
  // The name the participant of `writer` (a sample's publication handle) announced in discovery;
  // "" if that participant is unknown (not discovered, or gone).
  std::string participant_name_of(const eprosima::fastdds::dds::InstanceHandle_t& writer) const;
  std::vector<std::string> participant_names_of(const std::vector<eprosima::fastdds::dds::InstanceHandle_t>& endpoints) const;
  // How many participants named `name` of this participant's graph are discovered now (not left,
  // lease holding).
  int participants_in_graph(const std::string& name) const;

 private:
  class Discovery;
  eprosima::fastdds::dds::Topic* topic(const std::string& name, eprosima::fastdds::dds::TypeSupport& type);
  // Why an endpoint may have been refused: its identity's grants ("" without security).
  std::string denied_by_security(const std::string& action) const;

  std::string name_;
  std::string identity_;  // its DDS Security identity, "" without security
  bool discovery_server_ = false;  // a Discovery Server's client
  std::unique_ptr<Discovery> discovery_;  // outlives participant_, which calls it
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

template <class Msg, class PubSubType>
class Writer : private eprosima::fastdds::dds::DataWriterListener {
 public:
  Writer(Participant& participant, const std::string& topic, const std::string& profile)
      : Writer(participant, topic, profile, new PubSubType()) {}
  // With a type support of the caller's (e.g. one whose size bound is set for this writer); owns it.
  Writer(Participant& participant, const std::string& topic, const std::string& profile, PubSubType* type)
      : participant_(participant),
        writer_(participant.create_writer(topic, eprosima::fastdds::dds::TypeSupport(type), profile, this)) {}
  ~Writer() override { participant_.delete_writer(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  bool write(const Msg& sample) { return writer_->write(const_cast<Msg*>(&sample)); }
  int matched() const { return matches_.count(); }
  // The participant names of the matched readers ("" for one not discovered yet).
  std::vector<std::string> matched_participants() const { return participant_.participant_names_of(matches_.remotes()); }
  bool wait_for_readers(int at_least, std::chrono::milliseconds timeout) const {
    return matches_.wait_for(at_least, timeout);
  }
  // Waits until every reliable reader acknowledged what was written.
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout) {
    return writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(timeout.count() / 1000.0)) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }

 private:
  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& status) override {
    matches_.update(status.current_count, status.current_count_change, status.last_subscription_handle);
  }

  Participant& participant_;
  MatchCounter matches_;
  eprosima::fastdds::dds::DataWriter* writer_;
};

// How long a process waits at exit for its readers to acknowledge what it wrote, all writers
// together: a reader that died (it never acknowledges) costs this once, so the graph still stops
// promptly after a kill -9 of one of its processes.
inline constexpr std::chrono::milliseconds kAcknowledgmentBudget{1000};

// The end of this process's exit budget: `budget` from the first call, the same for every later
// call, so every wait of a process at exit (its data writers, then its lifecycle status) shares it.
std::chrono::steady_clock::time_point exit_acknowledgment_deadline(std::chrono::milliseconds budget);

// Waits until every reliable reader of each writer acknowledged what it was sent, all within the
// process's one exit budget (exit_acknowledgment_deadline); false if some did not. In short slices:
// Fast DDS starts a wait's timeout once it holds the writer's lock, which a write to a killed
// reader's shared-memory port holds for up to a second (the port's health check), so one long
// wait could end a second past the budget.
template <class... Writers>
bool wait_for_acknowledgments(std::chrono::milliseconds budget, Writers&... writers) {
  constexpr std::chrono::milliseconds kSlice{20};
  const auto deadline = exit_acknowledgment_deadline(budget);
  auto left = [&] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()));
  };
  for (;;) {
    bool all = true;
    ((all = writers.wait_for_acknowledgments(std::min(kSlice, left())) && all), ...);
    if (all) return true;
    if (left().count() == 0) return false;
  }
}

// The graph's processes a process waits for before its first sample: `peers` (participant names,
// e.g. the supervisor's process table) that the catalog lists as readers of `topic` and that no
// matched reader (`matched`: their participant names) belongs to yet.
std::vector<std::string> peers_not_matched(const topics::Topic& topic, const std::vector<std::string>& peers,
                                           const std::vector<std::string>& matched);
// "a,b,c" as names; throws std::invalid_argument naming `what` for an empty or repeated name.
std::vector<std::string> parse_peers(const std::string& list, const std::string& what);

// An exception out of a reader's callback: logged as one line naming the topic, counted, and the
// process asked to stop (Shutdown::request), instead of escaping into Fast DDS's thread.
void report_listener_exception(const std::string& topic, const char* what);
// How many callbacks threw; run_main turns a clean exit into exit code 2 when this is > 0.
std::uint64_t listener_exceptions();

// The samples of one topic whose payload did not decode in this process, from any thread: the
// first is warned about (one line), the total goes into the process's exit summary.
class DecodeFailures {
 public:
  // One per topic and process, alive until exit.
  static DecodeFailures& of(const std::string& topic);
  void add();
  std::uint64_t count() const { return count_.load(); }

 private:
  explicit DecodeFailures(std::string topic) : topic_(std::move(topic)) {}
  const std::string topic_;
  std::atomic<std::uint64_t> count_{0};
};
// "; 3 samples of trep/plant/state did not decode" (every topic with failures), or "" if none:
// the tail of a process's summary line.
std::string undecodable_note();

// The generated type support, except that a payload that does not decode is counted and flagged
// (failed_on_this_thread) instead of crashing or vanishing: the generated code lets every Fast CDR
// exception but NotEnoughMemory escape take_next_sample (a bool byte of 2 aborts the process), and
// Fast DDS 2.9.1 drops a sample whose deserialize returned false without a trace (later versions
// hand it over as valid: the flag keeps it from the callback there too).
template <class PubSubType>
class CheckedType : public PubSubType {
 public:
  explicit CheckedType(DecodeFailures& failures) : failures_(failures) {}
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    bool ok = false;
    try {
      ok = PubSubType::deserialize(payload, data);
    } catch (const std::exception&) {
      ok = false;
    }
    if (!ok) failures_.add();
    failed_on_this_thread() = !ok;
    return ok;
  }
  // Whether the last deserialize on this thread failed: a reader's take runs it on the taking thread.
  static bool& failed_on_this_thread() {
    thread_local bool failed = false;
    return failed;
  }

 private:
  DecodeFailures& failures_;
};

// Delivers each valid sample to `on_sample` on the DDS listener thread (the lowest-latency path);
// samples that do not decode are counted (DecodeFailures) and never delivered.
template <class Msg, class PubSubType>
class Reader : private eprosima::fastdds::dds::DataReaderListener {
 public:
  using Callback = std::function<void(const Msg&, const eprosima::fastdds::dds::SampleInfo&)>;

  Reader(Participant& participant, const std::string& topic, const std::string& profile, Callback on_sample)
      : participant_(participant), topic_(topic), on_sample_(std::move(on_sample)) {
    // The callback must exist before the first sample can arrive.
    reader_ = participant.create_reader(
        topic, eprosima::fastdds::dds::TypeSupport(new CheckedType<PubSubType>(DecodeFailures::of(topic))), profile, this);
  }
  ~Reader() override { participant_.delete_reader(reader_); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  int matched() const { return matches_.count(); }
  // The participant names of the matched writers ("" for one not discovered yet).
  std::vector<std::string> matched_participants() const { return participant_.participant_names_of(matches_.remotes()); }
  bool wait_for_writers(int at_least, std::chrono::milliseconds timeout) const {
    return matches_.wait_for(at_least, timeout);
  }

 private:
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    eprosima::fastdds::dds::SampleInfo info;
    bool& failed = CheckedType<PubSubType>::failed_on_this_thread();
    failed = false;
    while (reader->take_next_sample(&sample_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || std::exchange(failed, false)) continue;
      try {
        on_sample_(sample_, info);
      } catch (const std::exception& e) {
        report_listener_exception(topic_, e.what());
      }
    }
  }
  void on_subscription_matched(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::SubscriptionMatchedStatus& status) override {
    matches_.update(status.current_count, status.current_count_change, status.last_publication_handle);
  }

  Participant& participant_;
  std::string topic_;
  Callback on_sample_;
  Msg sample_;
  MatchCounter matches_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
};

}  // namespace trep::dds
