#pragma once
// The logger process: subscribes to every topic of the graph (and any trep/... topic named in its
// config) and writes the serialized payloads as they arrived into one MCAP file per run.
// Schema: encoding omgidl, name = scoped IDL struct name, data = the IDL text; message encoding cdr;
// channel metadata: the reader's QoS; publish time = source timestamp; log time = receive time
// (clock "wall"), or with clock "sim" (a simulated lockstep run, as rosbag2's use_sim_time) the
// sample's plant time stamp_s (trep/viz/scene: its first entity's timestamp, the state's stamp_s),
// and for a sample without one the newest plant time recorded so far (the plan, published before
// the first state, at 0).
// Metadata records: "trep.recording" (graph, dds_partition, domain_id, clock) at the start, and
// "trep.sources" (topic -> how many writers were recorded) at the end.
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include "trep/components/dds.hpp"
#include "trep/logger/mcap.hpp"

namespace trep::logger {

inline constexpr const char* kRecordingMetadata = "trep.recording";
inline constexpr const char* kSourcesMetadata = "trep.sources";
// Per topic, the resent copies logged once (a lockstep loop's resend by seq; "0" when none).
inline constexpr const char* kResentMetadata = "trep.resent";

struct TopicSpec {
  std::string topic;
  std::string type_name;     // scoped IDL name, e.g. trep::PlantState
  std::string qos_profile;   // reader profile in the QoS file
};

struct RecorderOptions {
  std::string output_file;   // the final .mcap path (written as .mcap.active until closed)
  mcap::WriterOptions writer;
  std::vector<TopicSpec> topics;
  // Stream topics read best-effort: the recorder never back-pressures a writer and costs less per
  // sample, but may miss samples (counted from the writers' sequence numbers). Reliable by default.
  bool best_effort = false;
  bool sim_clock = false;    // log time from the samples' plant time (see above)
  // Waits up to the given time for the recording to end; true once it should. Empty: Ctrl-C
  // (Shutdown::wait_for). A composed deployment's container stops its logger after the others.
  std::function<bool(std::chrono::nanoseconds)> wait_for_stop;
};

// Every topic of the catalog (trep/components/topics.hpp), read with its reader profile.
std::vector<TopicSpec> default_topics();

// Logger YAML: {compression, chunk_size_bytes, chunk_duration_ms, reliability: reliable | best_effort,
//               topics: [{name, type, qos_profile}]}
// (extra topics are added to the defaults; names must start with "trep/" and types exist in the IDL).
// Throws config::ConfigError naming the key.
void load_recorder_config(const std::string& path, RecorderOptions& options);
// Throws std::invalid_argument if a topic's type is not one of the IDL's.
void validate_topics(const std::vector<TopicSpec>& topics);

int run_recorder(const RecorderOptions& options, const dds::DdsOptions& dds);

}  // namespace trep::logger
