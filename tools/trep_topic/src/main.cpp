// trep-topic: the live graph from the outside. Lists the domain's topics and endpoints from DDS
// discovery, shows a topic's type as announced, prints decoded samples, measures rates, and
// publishes one sample. It joins passively: best-effort readers on stream topics (a reliable
// writer never waits for them), so it never back-pressures a lockstep run.
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastrtps/types/DynamicType.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "observer.hpp"
#include "trep/components/app.hpp"
#include "trep/components/command_line.hpp"
#include "trep/components/dds.hpp"
#include "trep/components/security.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/topics.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/payload.hpp"
#include "trep/inspect/raw_type.hpp"

namespace {

using namespace trep;
using namespace trep::topic_tool;
namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
namespace xt = eprosima::fastrtps::types;
using eprosima::fastrtps::types::ReturnCode_t;
using std::chrono::milliseconds;

constexpr const char* kName = "trep-topic";

// Exit 1: the command was fine, but what it looks for is not there.
struct NothingFound : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  int domain = -1;
  std::string graph;  // empty: every graph
  std::string qos_file;
  std::string security_dir;  // empty: TREP_SECURITY_DIR or none
  std::string identity = "trep_topic";
  double timeout_s = 3.0;

  std::string security() const { return security_dir.empty() ? trep::dds::security_dir_from_env() : security_dir; }

  int domain_id() const { return domain >= 0 ? domain : trep::dds::domain_from_env(0); }
  std::string qos() const { return qos_file.empty() ? trep::dds::default_qos_file() : qos_file; }
  milliseconds timeout() const { return milliseconds(static_cast<long>(timeout_s * 1000)); }
  // Readers join every partition (our graphs, and anyone's default partition); one graph's otherwise.
  // A secure identity is granted our graphs' partitions only.
  std::vector<std::string> reader_partitions() const {
    if (!graph.empty()) return {trep::dds::graph_partition(graph)};
    return {security().empty() ? "*" : "trep.*"};
  }
  std::string where() const {
    return fmt::format("domain {} ({})", domain_id(), graph.empty() ? "every graph" : "graph " + graph);
  }
  bool shows(const EndpointInfo& e) const { return graph.empty() || in_graph(e.partitions, graph); }
};

void add_common(CLI::App& app, Options& o) {
  app.add_option("--domain", o.domain, "DDS domain id (default: $TREP_DOMAIN or 0)")->check(integer_in(0, 232));
  app.add_option("--graph", o.graph, "only this graph (DDS partition trep.<graph>; default: every graph and partition)")
      ->check([](const std::string& graph) { return trep::dds::graph_id_problem(graph); });
  app.add_option("--timeout", o.timeout_s, "how long to wait for discovery or the first sample [s] (default 3)")
      ->check(positive_up_to(600, "s"));
  app.add_option("--qos", o.qos_file, "Fast DDS QoS XML profiles (default: $TREP_QOS_FILE or deploy/qos.xml)")
      ->check(CLI::ExistingFile);
  trep::add_security_option(app, o.security_dir);
  app.add_option("--identity", o.identity,
                 "with --security: the identity to join as (default trep_topic, read-only; trep_operator may also "
                 "write the e-stop)");
}

void check_topic_name(const std::string& topic) {
  const bool ok = !topic.empty() && topic.size() <= 255 && std::all_of(topic.begin(), topic.end(), [](char c) {
    return std::isgraph(static_cast<unsigned char>(c)) && c != '*' && c != '?' && c != '[' && c != ']';
  });
  if (!ok)
    throw std::invalid_argument(fmt::format("'{}' is not a topic name (1 to 255 printable characters, no spaces or wildcards)", topic));
}

std::string qos_text(const EndpointInfo& e) {
  return fmt::format("{} {}", e.reliable ? "RELIABLE" : "BEST_EFFORT", e.durability);
}

std::string type_info_text(const EndpointInfo& e) {
  if (e.type_object) return e.announced_type ? "TypeObject" : "TypeObject (not resolvable here)";
  if (e.type_information) return "TypeInformation only";
  return "none";
}

std::string who(const ParticipantInfo& p, const EndpointInfo& e) {
  std::string text = p.name.empty() ? "?" : p.name;
  if (!p.process.empty()) text += " pid " + p.process;
  if (!p.host.empty()) text += " on " + p.host;
  return fmt::format("{} (guid {})", text, prefix_text(e.guid.guidPrefix));
}

void print_endpoint(const Observer& observer, const EndpointInfo& e) {
  std::printf("  %s %s\n      graph %s, %s, history not announced, type information: %s\n", e.is_writer ? "writer" : "reader",
              who(observer.participant_of(e.guid), e).c_str(), graph_text(e.partitions).c_str(), qos_text(e).c_str(),
              type_info_text(e).c_str());
}

std::string catalog_text(const std::string& topic) {
  const topics::Topic* t = topics::find(topic);
  if (t == nullptr) return "";
  return fmt::format("  catalog: {}, written by {}; profiles {} / {}", topics::role_name(t->role), t->written_by,
                     t->writer_profile, t->reader_profile);
}

// Topic -> its endpoints (shown ones only), sorted by topic name.
std::map<std::string, std::vector<EndpointInfo>> by_topic(const Observer& observer, const Options& o) {
  std::map<std::string, std::vector<EndpointInfo>> out;
  for (const EndpointInfo& e : observer.endpoints())
    if (o.shows(e)) out[e.topic].push_back(e);
  for (auto& [topic, list] : out)
    std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.is_writer > b.is_writer; });
  return out;
}

std::string types_of(const std::vector<EndpointInfo>& list) {
  std::set<std::string> types;
  for (const auto& e : list) types.insert(e.type_name);
  return fmt::format("{}", fmt::join(types, ", "));
}

// --- list ------------------------------------------------------------------------------------

int run_list(const Options& o) {
  Observer observer(o.domain_id(), o.qos(), {}, o.security(), o.identity);
  const auto start = std::chrono::steady_clock::now();
  observer.settle(std::min(o.timeout(), milliseconds(2000)), milliseconds(750), o.timeout());
  const auto topics = by_topic(observer, o);
  if (topics.empty())
    throw NothingFound(fmt::format("no topics on {} (discovery listened {:.1f} s)", o.where(),
                                   std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  std::printf("%zu topics on %s\n", topics.size(), o.where().c_str());
  for (const auto& [topic, list] : topics) {
    const auto writers = std::count_if(list.begin(), list.end(), [](const auto& e) { return e.is_writer; });
    std::printf("%s  [%s]  %ld writers, %ld readers\n", topic.c_str(), types_of(list).c_str(), static_cast<long>(writers),
                static_cast<long>(list.size() - writers));
    for (const auto& e : list) print_endpoint(observer, e);
  }
  return 0;
}

// --- the type of a topic ---------------------------------------------------------------------

struct TopicType {
  std::string type_name;
  xt::DynamicType_ptr type;
  std::string source;  // where the description came from
};

// The description of `topic`'s type: a writer's (else a reader's) announced TypeObject, else our
// compiled type of that name.
std::optional<TopicType> type_of(const std::vector<EndpointInfo>& list) {
  for (bool writers : {true, false})
    for (const auto& e : list)
      if (e.is_writer == writers && e.announced_type)
        return TopicType{e.type_name, e.announced_type,
                         fmt::format("the TypeObject a {} announced in discovery", writers ? "writer" : "reader")};
  for (const auto& e : list)
    if (auto compiled = inspect::compiled_type(e.type_name))
      return TopicType{e.type_name, compiled, "trep's compiled types (idl/trep.idl): no endpoint announced a TypeObject"};
  return std::nullopt;
}

std::string no_type_message(const std::string& topic, const std::vector<EndpointInfo>& list) {
  return fmt::format("{}: type {} is not one of trep's and no endpoint announced a TypeObject for it: cannot {}", topic,
                     types_of(list), "decode it");
}

// Waits for an endpoint of `topic` (a writer if `writer`), then a little longer for the rest.
std::vector<EndpointInfo> wait_for_topic(const Observer& observer, const Options& o, const std::string& topic, bool writer) {
  auto matching = [&] {
    std::vector<EndpointInfo> out;
    for (const auto& e : observer.endpoints())
      if (e.topic == topic && o.shows(e)) out.push_back(e);
    return out;
  };
  auto found = [&] {
    for (const auto& e : matching())
      if (!writer || e.is_writer) return true;
    return false;
  };
  // A writer is what info wants most (its announced type); readers alone do after the timeout.
  auto found_writer = [&] {
    for (const auto& e : matching())
      if (e.is_writer) return true;
    return false;
  };
  if (!observer.wait_until(found_writer, o.timeout()) && !found()) {
    const auto any = matching();
    if (writer && !any.empty())
      throw NothingFound(fmt::format("{}: no writer on {} within {:g} s ({} readers)", topic, o.where(), o.timeout_s, any.size()));
    throw NothingFound(fmt::format("{}: no {} on {} within {:g} s (`trep-topic list` shows what there is)", topic,
                                   writer ? "writer" : "writer or reader", o.where(), o.timeout_s));
  }
  observer.settle(milliseconds(300), milliseconds(300), milliseconds(1500));
  auto list = matching();
  std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.is_writer > b.is_writer; });
  return list;
}

// --- info ------------------------------------------------------------------------------------

int run_info(const Options& o, const std::string& topic) {
  check_topic_name(topic);
  Observer observer(o.domain_id(), o.qos(), {}, o.security(), o.identity);
  const auto list = wait_for_topic(observer, o, topic, false);
  std::printf("%s  [%s]  on %s\n", topic.c_str(), types_of(list).c_str(), o.where().c_str());
  if (const std::string c = catalog_text(topic); !c.empty()) std::printf("%s\n", c.c_str());
  for (const auto& e : list) print_endpoint(observer, e);
  const auto type = type_of(list);
  if (!type) {
    std::fflush(stdout);
    throw NothingFound(no_type_message(topic, list));
  }
  std::printf("type %s, from %s:\n%s", type->type_name.c_str(), type->source.c_str(), inspect::describe_type(type->type).c_str());
  return 0;
}

// --- raw reading -----------------------------------------------------------------------------

struct Received {
  std::vector<std::uint8_t> bytes;
  rtps::GUID_t writer;
  double source_s = 0, received_s = 0;
};

double seconds_of(const eprosima::fastrtps::rtps::Time_t& t) { return t.seconds() + t.nanosec() * 1e-9; }

// A raw reader of one topic: samples queue up for the main thread; its matched writers are counted.
class RawReader : public fdds::DataReaderListener {
 public:
  RawReader(Observer& observer, const std::string& topic, const std::vector<EndpointInfo>& writers) : observer_(observer) {
    const EndpointInfo& w = writers.front();
    type_ = fdds::TypeSupport(new inspect::RawPubSubType(w.type_name, w.keyed));
    if (type_.register_type(observer.participant()) != ReturnCode_t::RETCODE_OK)
      throw std::runtime_error(fmt::format("cannot register type {}", w.type_name));
    topic_ = observer.participant()->create_topic(topic, w.type_name, fdds::TOPIC_QOS_DEFAULT);
    if (topic_ == nullptr) throw std::runtime_error(fmt::format("cannot create topic {}", topic));
    // Passive: best-effort (a reliable writer never waits for it) and volatile; a latched topic
    // of ours is read as its catalog says (reliable, transient local: a keep-last writer never
    // waits either), so the newest sample arrives at once.
    fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
    const topics::Topic* t = topics::find(topic);
    if (t != nullptr && t->role == topics::Role::Latched && w.type_name == t->type_name) {
      qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;  // several writers' newest (trep/lifecycle): none overwritten
    } else {
      qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
      qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      qos.history().depth = 1000;
    }
    qos.data_sharing().off();
    reader_ = observer.subscriber()->create_datareader(topic_, qos, this);
    if (reader_ == nullptr) {
      fdds::Log::Flush();
      throw std::runtime_error(fmt::format("cannot create a reader of {}", topic));
    }
  }
  ~RawReader() override {
    if (reader_ != nullptr) observer_.subscriber()->delete_datareader(reader_);
    if (topic_ != nullptr) observer_.participant()->delete_topic(topic_);
  }

  // The next sample, waiting up to `timeout`; nullopt on timeout, shutdown, or once every
  // matched writer is gone (after at least one matched).
  std::optional<Received> next(milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::unique_lock<std::mutex> lock(mutex_);
    while (queue_.empty()) {
      if (Shutdown::requested() || std::chrono::steady_clock::now() >= deadline) return std::nullopt;
      if (ever_matched_ && matched_ == 0) return std::nullopt;
      cv_.wait_for(lock, milliseconds(50));
    }
    Received r = std::move(queue_.front());
    queue_.pop_front();
    return r;
  }
  int matched() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return matched_;
  }
  bool writers_gone() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return ever_matched_ && matched_ == 0;
  }

 private:
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Received r{sample_.bytes, rtps::iHandle2GUID(info.publication_handle), seconds_of(info.source_timestamp),
                 seconds_of(info.reception_timestamp)};
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.size() < 100000) queue_.push_back(std::move(r));
      cv_.notify_all();
    }
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& status) override {
    std::lock_guard<std::mutex> lock(mutex_);
    matched_ = status.current_count;
    if (matched_ > 0) ever_matched_ = true;
    cv_.notify_all();
  }

  Observer& observer_;
  fdds::TypeSupport type_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  inspect::RawSample sample_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Received> queue_;
  int matched_ = 0;
  bool ever_matched_ = false;
};

std::vector<EndpointInfo> writers_of(const std::vector<EndpointInfo>& list) {
  std::vector<EndpointInfo> out;
  for (const auto& e : list)
    if (e.is_writer) out.push_back(e);
  return out;
}

std::string no_sample_message(const std::string& topic, const Options& o, const RawReader& reader, std::size_t writers) {
  return fmt::format("{}: no sample within {:g} s ({} writers on {}, {} matched this reader{})", topic, o.timeout_s, writers,
                     o.where(), reader.matched(),
                     reader.matched() == 0 ? ": a writer of another type name, key kind or an incompatible QoS" : "");
}

// --- echo ------------------------------------------------------------------------------------

std::string csv_cell(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

int run_echo(const Options& o, const std::string& topic, long count, bool csv, bool json) {
  check_topic_name(topic);
  Observer observer(o.domain_id(), o.qos(), o.reader_partitions(), o.security(), o.identity);
  const auto writers = writers_of(wait_for_topic(observer, o, topic, true));
  const auto type = type_of(writers);
  if (!type) throw NothingFound(no_type_message(topic, writers));
  const inspect::DynamicDecoder decoder(type->type);
  const std::string note = fmt::format("{}: decoding {} with {}", topic, type->type_name, type->source);
  if (csv || json) std::fprintf(stderr, "%s\n", note.c_str());
  else std::printf("# %s\n", note.c_str());
  RawReader reader(observer, topic, writers);
  long printed = 0, undecodable = 0;
  bool header = false;
  std::vector<inspect::Field> fields;
  while (count <= 0 || printed < count) {
    const auto sample = reader.next(printed == 0 ? o.timeout() : milliseconds(24L * 3600 * 1000));
    if (!sample) {
      if (printed == 0 && !Shutdown::requested()) throw NothingFound(no_sample_message(topic, o, reader, writers.size()));
      break;  // Ctrl-C, or every writer left
    }
    try {
      if (json) {
        std::printf("%s\n", decoder.decode_json(sample->bytes.data(), sample->bytes.size()).c_str());
      } else {
        decoder.decode(sample->bytes.data(), sample->bytes.size(), fields);
        if (csv) {
          if (!header) {
            std::vector<std::string> names;
            for (const auto& f : fields) names.push_back(csv_cell(f.name));
            std::printf("%s\n", fmt::format("{}", fmt::join(names, ",")).c_str());
            header = true;
          }
          std::vector<std::string> cells;
          for (const auto& f : fields) cells.push_back(csv_cell(f.text));
          std::printf("%s\n", fmt::format("{}", fmt::join(cells, ",")).c_str());
        } else {
          EndpointInfo w;
          const bool known = observer.writer(sample->writer, w);
          const ParticipantInfo p = observer.participant_of(sample->writer);
          std::printf("--- %s #%ld from %s, graph %s, source time %.6f\n", topic.c_str(), printed + 1,
                      p.name.empty() ? "?" : p.name.c_str(), known ? graph_text(w.partitions).c_str() : "?", sample->source_s);
          for (const auto& f : fields) std::printf("%s: %s\n", f.name.c_str(), f.text.c_str());
        }
      }
      ++printed;
    } catch (const std::exception& e) {
      if (++undecodable <= 3) std::fprintf(stderr, "%s: %s\n", topic.c_str(), e.what());
    }
    std::fflush(stdout);
  }
  if (printed == 0 && undecodable > 0)
    throw NothingFound(fmt::format("{}: none of {} samples decoded as {}", topic, undecodable, type->type_name));
  return 0;
}

// --- status ----------------------------------------------------------------------------------

// A CSV cell's text ("a, b" quoted, quotes doubled) as plain text.
std::string unquoted_csv(const std::string& cell) {
  if (cell.size() < 2 || cell.front() != '"' || cell.back() != '"') return cell;
  std::string out;
  for (std::size_t i = 1; i + 1 < cell.size(); ++i) {
    out += cell[i];
    if (cell[i] == '"' && cell[i + 1] == '"') ++i;
  }
  return out;
}

// The newest trep/lifecycle status of every process, one row each, by graph then process.
int run_status(const Options& o) {
  Observer observer(o.domain_id(), o.qos(), o.reader_partitions(), o.security(), o.identity);
  const auto writers = writers_of(wait_for_topic(observer, o, topics::kLifecycle.name, true));
  const auto type = inspect::compiled_type(topics::kLifecycle.type_name);
  const inspect::DynamicDecoder decoder(type);
  RawReader reader(observer, topics::kLifecycle.name, writers);
  std::map<std::pair<std::string, std::string>, std::map<std::string, std::string>> newest;  // (graph, process) -> fields
  std::vector<inspect::Field> fields;
  // Latched: every writer's newest arrives at once; the table is complete once the reader goes quiet.
  while (auto sample = reader.next(newest.empty() ? o.timeout() : milliseconds(300))) {
    try {
      decoder.decode(sample->bytes.data(), sample->bytes.size(), fields);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", topics::kLifecycle.name, e.what());
      continue;
    }
    std::map<std::string, std::string> row;
    for (const auto& f : fields) row[f.name] = unquoted_csv(f.text);
    EndpointInfo w;
    const std::string graph = observer.writer(sample->writer, w) ? graph_text(w.partitions) : "?";
    newest[{graph, row["process"]}] = row;
  }
  if (newest.empty()) throw NothingFound(fmt::format("no lifecycle status on {} within {} s", o.where(), o.timeout_s));
  std::printf("%-20s %-18s %-9s %8s  %-16s %s\n", "graph", "process", "state", "pid", "host", "reason");
  for (auto& [key, row] : newest) {
    std::string state = row["state"];
    if (state.rfind("LIFECYCLE_", 0) == 0) state = state.substr(10);
    std::transform(state.begin(), state.end(), state.begin(), [](unsigned char c) { return std::tolower(c); });
    std::printf("%-20s %-18s %-9s %8s  %-16s %s\n", key.first.c_str(), key.second.c_str(), state.c_str(),
                row["pid"].c_str(), row["host"].c_str(), row["reason"].c_str());
  }
  return 0;
}

// --- hz --------------------------------------------------------------------------------------

struct Window {
  std::deque<double> received, latency;
  std::size_t size;
  void add(double received_s, double latency_s) {
    received.push_back(received_s);
    latency.push_back(latency_s);
    while (received.size() > size) received.pop_front(), latency.pop_front();
  }
};

int run_hz(const Options& o, const std::string& topic, long window_size, long reports) {
  check_topic_name(topic);
  Observer observer(o.domain_id(), o.qos(), o.reader_partitions(), o.security(), o.identity);
  const auto writers = writers_of(wait_for_topic(observer, o, topic, true));
  // For our types (with a seq member), the samples the reader missed, from the gaps in seq.
  std::unique_ptr<inspect::DynamicDecoder> decoder;
  if (auto compiled = inspect::compiled_type(writers.front().type_name)) decoder = std::make_unique<inspect::DynamicDecoder>(compiled);
  RawReader reader(observer, topic, writers);
  Window window{{}, {}, static_cast<std::size_t>(window_size)};
  std::map<rtps::GUID_t, std::uint64_t> last_seq;
  std::uint64_t missed = 0, total = 0;
  bool has_seq = decoder != nullptr;
  std::vector<inspect::Field> fields;
  long printed = 0;
  auto next_report = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (reports <= 0 || printed < reports) {
    const auto sample = reader.next(o.timeout());  // the first, and any gap: bounded
    if (!sample) {
      if (total == 0 && !Shutdown::requested()) throw NothingFound(no_sample_message(topic, o, reader, writers.size()));
      if (!Shutdown::requested() && !reader.writers_gone())
        std::fprintf(stderr, "%s: no sample for %g s\n", topic.c_str(), o.timeout_s);
      break;
    }
    ++total;
    window.add(sample->received_s, sample->received_s - sample->source_s);
    if (has_seq) {
      try {
        decoder->decode(sample->bytes.data(), sample->bytes.size(), fields);
        const auto seq_field = std::find_if(fields.begin(), fields.end(), [](const auto& f) { return f.name == "seq"; });
        if (seq_field == fields.end()) {
          has_seq = false;
        } else {
          const std::uint64_t seq = std::stoull(seq_field->text);
          auto [it, first] = last_seq.try_emplace(sample->writer, seq);
          if (!first && seq > it->second + 1) missed += seq - it->second - 1;
          if (seq > it->second) it->second = seq;
        }
      } catch (const std::exception&) {
        has_seq = false;
      }
    }
    if (std::chrono::steady_clock::now() < next_report || window.received.size() < 2) continue;
    next_report += std::chrono::seconds(1);
    const std::size_t n = window.received.size();
    double min = 1e300, max = 0, sum = 0, sum2 = 0;
    for (std::size_t i = 1; i < n; ++i) {
      const double d = window.received[i] - window.received[i - 1];
      min = std::min(min, d), max = std::max(max, d), sum += d, sum2 += d * d;
    }
    const double mean = sum / static_cast<double>(n - 1);
    const double std_dev = std::sqrt(std::max(0.0, sum2 / static_cast<double>(n - 1) - mean * mean));
    double lat_sum = 0, lat_max = 0;
    for (double l : window.latency) lat_sum += l, lat_max = std::max(lat_max, l);
    std::printf("%s: rate %.1f Hz  period min %.3f ms max %.3f ms std %.3f ms  latency mean %.3f ms max %.3f ms%s  (window %zu)\n",
                topic.c_str(), mean > 0 ? 1.0 / mean : 0.0, min * 1e3, max * 1e3, std_dev * 1e3,
                lat_sum / static_cast<double>(n) * 1e3, lat_max * 1e3,
                has_seq ? fmt::format("  missed {}", missed).c_str() : "", n);
    std::fflush(stdout);
    ++printed;
  }
  return 0;
}

// --- pub -------------------------------------------------------------------------------------

class MatchCount : public fdds::DataWriterListener {
 public:
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& status) override { count = status.current_count; }
  std::atomic<int> count{0};
};

int run_pub(const Options& o, const std::string& topic, const std::string& fields, bool force) {
  check_topic_name(topic);
  const topics::Topic* t = topics::find(topic);
  if (t == nullptr)
    throw std::invalid_argument(fmt::format("{}: pub publishes the topics of the trep catalog only (trep/bridge/estop, ...)", topic));
  if (t->moves_robot && !force)
    throw std::invalid_argument(fmt::format("{}: a sample there moves the robot; add --force to publish it", topic));
  const xt::DynamicType_ptr type = inspect::compiled_type(t->type_name);
  if (!type) throw std::runtime_error(fmt::format("{}: no compiled type {}", topic, t->type_name));
  const std::vector<std::uint8_t> bytes = inspect::encode_yaml(type, fields);  // std::invalid_argument: exit 2

  // Every trep graph unless one is named: a publisher in partition "trep.*" matches them all.
  Observer observer(o.domain_id(), o.qos(), {o.graph.empty() ? std::string("trep.*") : trep::dds::graph_partition(o.graph)},
                    o.security(), o.identity);
  fdds::TypeSupport support(t->make_type_support());
  support->auto_fill_type_information(false);  // as every trep writer: Cyclone rejects Fast DDS 2.9's (components/src/dds.cpp)
  if (observer.uses_discovery_server()) support->auto_fill_type_object(false);
  if (support.register_type(observer.participant()) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error(fmt::format("cannot register type {}", t->type_name));
  fdds::Topic* dds_topic = observer.participant()->create_topic(topic, t->type_name, fdds::TOPIC_QOS_DEFAULT);
  if (dds_topic == nullptr) throw std::runtime_error(fmt::format("cannot create topic {}", topic));
  MatchCount matches;
  fdds::DataWriter* writer = observer.publisher()->create_datawriter_with_profile(dds_topic, t->writer_profile, &matches);
  if (writer == nullptr) {
    fdds::Log::Flush();
    throw std::runtime_error(fmt::format("cannot create a writer on {} with profile {}{}", topic, t->writer_profile,
                                         o.security().empty() ? "" : ": DDS Security: identity '" + o.identity +
                                                                         "' has no grant to publish it"));
  }

  if (!observer.wait_until([&] { return matches.count > 0; }, o.timeout()))
    throw NothingFound(fmt::format("{}: no reader on {} matched within {:g} s: nothing published", topic, o.where(), o.timeout_s));
  observer.settle(milliseconds(300), milliseconds(300), milliseconds(1000));  // the other readers of the topic too

  void* sample = support->createData();
  const bool ok = inspect::deserialize_payload(*support, bytes.data(), bytes.size(), sample) && writer->write(sample);
  support->deleteData(sample);
  if (!ok) throw std::runtime_error(fmt::format("{}: the write failed", topic));
  const bool acknowledged =
      writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(o.timeout_s)) == ReturnCode_t::RETCODE_OK;
  std::printf("%s: published one %s to %d readers on %s%s\n", topic.c_str(), t->type_name, matches.count.load(),
              o.where().c_str(), acknowledged ? ", acknowledged" : " (not every reader acknowledged it)");
  return acknowledged ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Shutdown::install();
  CLI::App app{"trep-topic: the live DDS graph from the outside: topics, endpoints, types, samples, rates; "
               "joins passively (best-effort readers), every graph unless --graph names one"};
  app.require_subcommand(1);
  Options o;
  std::string topic, fields;
  long count = 0, window = 1000, reports = 0;
  bool csv = false, json = false, force = false;

  CLI::App* list = app.add_subcommand("list", "every topic on the domain: type, writers and readers (participant, pid, host, graph, QoS)");
  add_common(*list, o);
  CLI::App* info = app.add_subcommand("info", "one topic's endpoints and its type's structure (as announced, else trep's compiled type)");
  add_common(*info, o);
  info->add_option("topic", topic, "topic name")->required();
  CLI::App* echo = app.add_subcommand("echo", "decoded samples, field by field (the type as the writer announced it, else trep's)");
  add_common(*echo, o);
  echo->add_option("topic", topic, "topic name")->required();
  echo->add_option("--count", count, "stop after this many samples (default: until Ctrl-C or the writers leave)")
      ->check(integer_in(1, 1000000000L));
  auto* csv_flag = echo->add_flag("--csv", csv, "one CSV row per sample, a header row first");
  echo->add_flag("--json", json, "one JSON object per line")->excludes(csv_flag);
  CLI::App* hz = app.add_subcommand("hz", "rate, period min/max/std and latency (source timestamp to reception), once a second");
  add_common(*hz, o);
  hz->add_option("topic", topic, "topic name")->required();
  hz->add_option("--window", window, "samples the statistics cover (default 1000)")->check(integer_in(2, 1000000));
  hz->add_option("--reports", reports, "stop after this many reports (default: until Ctrl-C or the writers leave)")
      ->check(integer_in(1, 1000000));
  CLI::App* status = app.add_subcommand("status", "every process's lifecycle state (trep/lifecycle): graph, process, state, pid, host, reason");
  add_common(*status, o);
  CLI::App* pub = app.add_subcommand("pub", "publish one sample from YAML/JSON field values, e.g. pub trep/bridge/estop '{stop: true, source: operator}'");
  add_common(*pub, o);
  pub->add_option("topic", topic, "topic name (one of the trep catalog's)")->required();
  pub->add_option("fields", fields, "the sample's members as a YAML/JSON mapping (members left out are zero)")->required();
  pub->add_flag("--force", force, "publish on trep/controller/command or trep/plant/state too (they move the robot)");

  if (argc > 1 && argv[1][0] != '-') {
    try {
      app.get_subcommand(argv[1]);
    } catch (const CLI::OptionNotFound&) {
      std::fprintf(stderr, "%s: error: unknown subcommand '%s' (list, info, echo, hz, status, pub; see --help)\n", kName, argv[1]);
      return 2;
    }
  }
  if (const auto code = parse_command_line(app, argc, argv, kName)) return *code;
  int code = 2;
  try {
    if (*list) code = run_list(o);
    else if (*info) code = run_info(o, topic);
    else if (*echo) code = run_echo(o, topic, count, csv, json);
    else if (*hz) code = run_hz(o, topic, window, reports);
    else if (*status) code = run_status(o);
    else if (*pub) code = run_pub(o, topic, fields, force);
  } catch (const NothingFound& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "%s: %s\n", kName, e.what());
    code = 1;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "%s: error: %s\n", kName, e.what());
    code = 2;
  }
  fdds::Log::Flush();
  return code;
}
