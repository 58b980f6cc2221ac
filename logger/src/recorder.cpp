#include "trep/logger/recorder.hpp"

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastrtps/types/TypeObjectFactory.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <map>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "trep/components/config.hpp"
#include "trep/components/lifecycle.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/components/topics.hpp"
#include "trep/inspect/raw_type.hpp"
#include "foxgloveTypeObject.h"
#include "trepTypeObject.h"

namespace trep::logger {
namespace {

namespace fdds = eprosima::fastdds::dds;
using inspect::RawPubSubType;
using inspect::RawSample;

std::uint64_t to_ns(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<std::uint64_t>(t.seconds()) * 1'000'000'000ull + t.nanosec();
}

std::uint64_t wall_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

std::map<std::string, std::string> qos_metadata(const fdds::DataReaderQos& qos, const std::string& type_name,
                                                const std::string& profile) {
  const bool reliable = qos.reliability().kind == fdds::RELIABLE_RELIABILITY_QOS;
  const char* durability = qos.durability().kind == fdds::VOLATILE_DURABILITY_QOS          ? "VOLATILE"
                           : qos.durability().kind == fdds::TRANSIENT_LOCAL_DURABILITY_QOS ? "TRANSIENT_LOCAL"
                                                                                           : "PERSISTENT";
  const bool keep_all = qos.history().kind == fdds::KEEP_ALL_HISTORY_QOS;
  return {{"dds_type", type_name},
          {"qos_profile", profile},
          {"reliability", reliable ? "RELIABLE" : "BEST_EFFORT"},
          {"durability", durability},
          {"history", keep_all ? "KEEP_ALL" : fmt::format("KEEP_LAST {}", qos.history().depth)}};
}

// Where a type carries the plant time. The per-period types start {u64 seq, double stamp_s}, which
// little-endian CDR puts at payload bytes 12..19 (after the 4-byte header). trep_scene's
// foxglove::SceneUpdate starts {sequence deletions, sequence entities, ...}: with no deletions
// (bytes 4..7 zero) and an entity (8..11 non-zero), the first entity's Time {u32 sec, u32 nsec},
// the state's stamp_s, is at bytes 12..19.
enum class Stamped { No, SeqStamp, SceneEntity };

Stamped stamp_layout(const std::string& type_name) {
  if (type_name == topics::kPlantState.type_name || type_name == topics::kCommand.type_name ||
      type_name == topics::kDiagnostics.type_name || type_name == topics::kBaseEstimate.type_name)
    return Stamped::SeqStamp;
  return type_name == topics::kScene.type_name ? Stamped::SceneEntity : Stamped::No;
}

// The plant's clock as the samples carry it.
class SimClock {
 public:
  // Called under the writer mutex.
  std::uint64_t log_time_ns(const std::vector<std::uint8_t>& payload, Stamped stamped) {
    constexpr std::size_t kStampAt = 4 + 8;
    if (stamped == Stamped::No || payload.size() < kStampAt + 8 || payload[1] != 0x01) return newest_ns_;
    double stamp_s = 0;
    if (stamped == Stamped::SeqStamp) {
      std::memcpy(&stamp_s, payload.data() + kStampAt, sizeof stamp_s);
    } else {
      std::uint32_t deletions = 0, entities = 0, sec = 0, nsec = 0;
      std::memcpy(&deletions, payload.data() + 4, 4);
      std::memcpy(&entities, payload.data() + 8, 4);
      std::memcpy(&sec, payload.data() + kStampAt, 4);
      std::memcpy(&nsec, payload.data() + kStampAt + 4, 4);
      if (deletions != 0 || entities == 0 || nsec >= 1'000'000'000u) return newest_ns_;
      stamp_s = sec + nsec * 1e-9;
    }
    // A garbage stamp (the fuzz sends some) keeps the clock where it is.
    if (std::isfinite(stamp_s) && stamp_s >= 0 && stamp_s < 1e9) {
      const auto ns = static_cast<std::uint64_t>(std::llround(stamp_s * 1e9));
      newest_ns_ = std::max(newest_ns_, ns);
      return ns;
    }
    return newest_ns_;
  }

 private:
  std::uint64_t newest_ns_ = 0;
};

// Writes every sample of one topic into the shared MCAP writer, and counts what it missed from
// the gaps in each writer's sequence numbers: that covers transport losses, a full history and
// samples a writer dropped, in either reliability, and never counts a reliable repair.
class TopicRecorder : public fdds::DataReaderListener {
 public:
  // `latched`: its writers keep only their newest sample, so earlier ones are not missed but replaced.
  // `sim_clock`: non-null for a log on the plant's clock; `stamped`: where the type holds the plant time.
  TopicRecorder(std::string topic, bool latched, std::uint16_t channel, mcap::Writer& writer, std::mutex& writer_mutex,
                SimClock* sim_clock, Stamped stamped)
      : topic_(std::move(topic)), latched_(latched), channel_(channel), writer_(writer), writer_mutex_(writer_mutex),
        sim_clock_(sim_clock), stamped_(stamped) {}

  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const std::uint64_t received = to_ns(info.reception_timestamp);
      std::lock_guard<std::mutex> lock(writer_mutex_);
      count_sequence(info.sample_identity);
      if (repeated(info.sample_identity.writer_guid())) continue;
      const std::uint64_t log_ns = sim_clock_ != nullptr ? sim_clock_->log_time_ns(sample_.bytes, stamped_)
                                   : received != 0     ? received
                                                       : wall_ns();
      writer_.write(channel_, sequence_++, log_ns, to_ns(info.source_timestamp), sample_.bytes.data(), sample_.bytes.size());
    }
  }

  const std::string& topic() const { return topic_; }
  std::uint32_t received() const { return sequence_; }
  // Samples missing between the first and the last one received from each writer.
  std::uint64_t missed() const { return missed_; }
  // Samples left out as copies of the previous one (the same bytes from the same writer):
  // a lockstep plant resends a state whose answer did not come, and the controller its answer.
  std::uint64_t repeated() const { return repeated_; }
  // Samples a writer had published before the first one recorded (it started before the match).
  std::uint64_t before_first() const { return before_first_; }
  // Writers whose samples were recorded (call under the writer mutex).
  std::size_t writers() const { return last_sequence_.size(); }

 private:
  void count_sequence(const eprosima::fastrtps::rtps::SampleIdentity& id) {
    const std::uint64_t seq = id.sequence_number().to64long();
    auto [last, first_sample] = last_sequence_.try_emplace(id.writer_guid(), seq);
    if (latched_) return;
    if (first_sample) {
      before_first_ += seq > 1 ? seq - 1 : 0;
      return;
    }
    if (seq > last->second + 1) missed_ += seq - last->second - 1;
    if (seq > last->second) last->second = seq;
  }

  // A writer's exact repeat of its previous sample of a per-period type (the same seq, the same
  // bytes) is a resend by the application: a lockstep plant resends a state whose answer did not
  // come, the controller its answer to it. Logged once.
  bool repeated(const eprosima::fastrtps::rtps::GUID_t& writer) {
    if (stamped_ != Stamped::SeqStamp) return false;
    auto [last, first] = last_payload_.try_emplace(writer, sample_.bytes);
    if (first) return false;
    if (last->second != sample_.bytes) {
      last->second = sample_.bytes;
      return false;
    }
    ++repeated_;
    return true;
  }

  const std::string topic_;
  const bool latched_;
  const std::uint16_t channel_;
  mcap::Writer& writer_;
  std::mutex& writer_mutex_;
  SimClock* const sim_clock_;
  const Stamped stamped_;
  RawSample sample_;
  std::uint32_t sequence_ = 0;  // MCAP sequence: per channel, from 0
  std::map<eprosima::fastrtps::rtps::GUID_t, std::uint64_t> last_sequence_;  // per writer
  std::map<eprosima::fastrtps::rtps::GUID_t, std::vector<std::uint8_t>> last_payload_;  // per writer
  std::uint64_t missed_ = 0, before_first_ = 0, repeated_ = 0;
};

}  // namespace

std::vector<TopicSpec> default_topics() {
  std::vector<TopicSpec> specs;
  for (const topics::Topic* t : topics::all()) specs.push_back({t->name, t->type_name, t->reader_profile});
  return specs;
}

void validate_topics(const std::vector<TopicSpec>& topics) {
  dds::register_idl_types();
  std::set<std::string> seen;
  for (const TopicSpec& t : topics) {
    if (eprosima::fastrtps::types::TypeObjectFactory::get_instance()->get_type_identifier(t.type_name, true) == nullptr)
      throw std::invalid_argument(fmt::format("topic {}: type '{}' is not defined in idl/trep.idl or idl/foxglove/", t.topic, t.type_name));
    if (!seen.insert(t.topic).second) throw std::invalid_argument(fmt::format("topic {} is listed twice", t.topic));
  }
}

void load_recorder_config(const std::string& path, RecorderOptions& options) {
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"compression", "chunk_size_bytes", "chunk_duration_ms", "reliability", "topics"});
  if (root.has("reliability")) options.best_effort = root["reliability"].as_choice({"reliable", "best_effort"}) == "best_effort";
  if (root.has("compression")) {
    try {
      options.writer.compression = mcap::parse_compression(root["compression"].as_string());
    } catch (const std::invalid_argument& e) {
      root["compression"].fail(e.what());
    }
  }
  if (root.has("chunk_size_bytes")) {
    options.writer.chunk_size_bytes = static_cast<std::size_t>(root["chunk_size_bytes"].as_int_in(1024, 1L << 30));
  }
  if (root.has("chunk_duration_ms"))
    options.writer.chunk_duration_ns = static_cast<std::uint64_t>(root["chunk_duration_ms"].as_positive_up_to(60000.0) * 1e6);
  if (root.has("topics")) {
    const config::Node topics = root["topics"];
    for (std::size_t i = 0; i < topics.size(); ++i) {
      const config::Node t = topics.at(i);
      t.expect_only({"name", "type", "qos_profile"});
      TopicSpec spec{t["name"].as_string(), t["type"].as_string(), t.get_string("qos_profile", dds::kStreamReaderProfile)};
      if (spec.topic.rfind("trep/", 0) != 0) t["name"].fail("recorded topics must start with 'trep/'");
      options.topics.push_back(spec);
      try {
        validate_topics(options.topics);
      } catch (const std::invalid_argument& e) {
        t.fail(e.what());
      }
    }
  }
}

int run_recorder(const RecorderOptions& options, const dds::DdsOptions& dds_options) {
  validate_topics(options.topics);
  std::filesystem::path out(options.output_file);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  mcap::Writer writer(options.output_file, options.writer);
  std::mutex writer_mutex;
  // Which graph the log is of: a log holds one graph's samples (the partition sees to it).
  writer.add_metadata(kRecordingMetadata, {{"graph", dds_options.graph},
                                           {"dds_partition", dds::graph_partition(dds_options.graph)},
                                           {"domain_id", std::to_string(dds_options.domain_id)},
                                           {"clock", options.sim_clock ? "sim" : "wall"}});
  SimClock sim_clock;

  dds::Participant participant("trep_logger", dds_options);
  // Its own participant: one participant holds one type support per type name, and this one's
  // trep::ProcessStatus is the recorder's pass-through type.
  dds::Participant status_participant("trep_logger", dds_options);
  lifecycle::Reporter lifecycle(status_participant, status_participant.name());
  std::map<std::string, std::uint16_t> schema_of_type;
  std::vector<std::unique_ptr<TopicRecorder>> recorders;
  std::vector<fdds::DataReader*> readers;
  for (const TopicSpec& spec : options.topics) {
    TopicSpec t = spec;
    if (options.best_effort && t.qos_profile == dds::kStreamReaderProfile) t.qos_profile = dds::kStreamBestEffortReaderProfile;
    auto schema = schema_of_type.find(t.type_name);
    if (schema == schema_of_type.end())
      schema = schema_of_type.emplace(t.type_name, writer.add_schema(t.type_name, "omgidl", idl::schema_text(t.type_name))).first;
    // The channel exists before its reader can deliver anything.
    const std::uint16_t channel = writer.add_channel(
        schema->second, t.topic, "cdr", qos_metadata(participant.reader_qos(t.qos_profile), t.type_name, t.qos_profile));
    const topics::Topic* known = topics::find(t.topic);
    const bool latched = known != nullptr && known->role == topics::Role::Latched;
    recorders.push_back(std::make_unique<TopicRecorder>(t.topic, latched, channel, writer, writer_mutex,
                                                        options.sim_clock ? &sim_clock : nullptr, stamp_layout(t.type_name)));
    fdds::DataReader* reader = participant.create_reader(t.topic, fdds::TypeSupport(new RawPubSubType(t.type_name)),
                                                         t.qos_profile, recorders.back().get());
    readers.push_back(reader);
  }
  spdlog::info("recording {} topics {} to {} ({} chunks of at most {} ms)", options.topics.size(),
               options.best_effort ? "best-effort" : "reliably", options.output_file,
               options.writer.compression == mcap::Compression::Zstd  ? "zstd"
               : options.writer.compression == mcap::Compression::Lz4 ? "lz4"
                                                                      : "uncompressed",
               options.writer.chunk_duration_ns / 1'000'000);

  // No data waits unflushed longer than the chunk duration bound, even when the traffic stops:
  // checked every kFlushCheck, a chunk is flushed once older than the bound minus that period.
  constexpr auto kFlushCheck = std::chrono::milliseconds(10);
  const std::uint64_t check_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(kFlushCheck).count();
  const std::uint64_t max_age_ns =
      options.writer.chunk_duration_ns > 2 * check_ns ? options.writer.chunk_duration_ns - check_ns : check_ns;
  lifecycle.report(LifecycleState::LIFECYCLE_READY, fmt::format("recording {} topics", options.topics.size()));
  const auto wait_for_stop = options.wait_for_stop ? options.wait_for_stop
                                                   : std::function<bool(std::chrono::nanoseconds)>(Shutdown::wait_for);
  while (!wait_for_stop(kFlushCheck)) {
    std::lock_guard<std::mutex> lock(writer_mutex);
    writer.flush_if_older(wall_ns(), max_age_ns);
  }
  lifecycle.report(LifecycleState::LIFECYCLE_STOPPING, "closing the log");
  // Stop reception first: everything already taken is in the writer and gets written by close().
  for (fdds::DataReader* r : readers) participant.delete_reader(r);
  {
    std::lock_guard<std::mutex> lock(writer_mutex);
    // How many writers each topic had: more than one on a per-period topic means a mixed log.
    std::map<std::string, std::string> sources;
    for (const auto& r : recorders) sources[r->topic()] = std::to_string(r->writers());
    writer.add_metadata(kSourcesMetadata, sources);
    std::map<std::string, std::string> resent;
    for (const auto& r : recorders) resent[r->topic()] = std::to_string(r->repeated());
    writer.add_metadata(kResentMetadata, resent);
    writer.close();
  }
  std::uint64_t total = 0, missed = 0;
  for (const auto& r : recorders) {
    total += r->received();
    missed += r->missed();
  }
  std::printf("logger: %s: %llu messages\n", writer.final_path().c_str(), static_cast<unsigned long long>(total));
  for (const auto& r : recorders) {
    std::string note;
    if (r->missed()) note += fmt::format("  ({} missed)", r->missed());
    if (r->before_first()) note += fmt::format("  ({} published before the first recorded)", r->before_first());
    if (r->repeated()) note += fmt::format("  ({} resent copies logged once)", r->repeated());
    std::printf("logger:   %-32s %8u%s\n", r->topic().c_str(), r->received(), note.c_str());
  }
  if (missed > 0) std::printf("logger: %llu samples missed\n", static_cast<unsigned long long>(missed));
  std::fflush(stdout);
  lifecycle.report(LifecycleState::LIFECYCLE_FINISHED, fmt::format("{} messages in {}", total, writer.final_path()));
  return 0;
}

}  // namespace trep::logger
