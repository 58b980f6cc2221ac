#include "play.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>

#include "trep/components/shutdown.hpp"
#include "trep/components/topics.hpp"
#include "trep/inspect/raw_type.hpp"
#include "trep/logger/mcap.hpp"

namespace trep::log_tool {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

// One played channel: a pass-through writer of the recorded type, with the catalog's QoS.
struct PlayedTopic {
  std::string topic;
  fdds::DataWriter* writer = nullptr;
  std::uint64_t written = 0, failed = 0;
};

std::string recorded_type(const mcap::Channel& c, const mcap::FileInfo& info) {
  if (const auto it = c.metadata.find("dds_type"); it != c.metadata.end()) return it->second;
  for (const mcap::Schema& s : info.schemas)
    if (s.id == c.schema_id) return s.name;
  return "";
}

// A writer's matched-reader count, from its status (no listener needed).
int readers_of(fdds::DataWriter* writer) {
  fdds::PublicationMatchedStatus status;
  return writer->get_publication_matched_status(status) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK
             ? status.current_count
             : 0;
}

}  // namespace

int play(const PlayOptions& o) {
  if (!(o.rate > 0 && o.rate <= 1000)) throw std::invalid_argument(fmt::format("--rate: expected (0, 1000], got {}", o.rate));
  const mcap::FileInfo info = mcap::read_file(o.file);
  if (!info.complete)
    throw std::invalid_argument(fmt::format("{}: truncated or damaged: `trep-log recover {}` first", o.file, o.file));
  std::map<std::uint16_t, const mcap::Channel*> chosen;
  std::vector<std::string> present;
  for (const mcap::Channel& c : info.channels) present.push_back(c.topic);
  for (const std::string& t : o.topics)
    if (std::find(present.begin(), present.end(), t) == present.end())
      throw std::invalid_argument(fmt::format("--topics: {} is not in {} (topics: {})", t, o.file, fmt::join(present, ", ")));
  for (const mcap::Channel& c : info.channels) {
    if (!o.topics.empty() && std::find(o.topics.begin(), o.topics.end(), c.topic) == o.topics.end()) continue;
    if (info.message_count.count(c.id) == 0 || info.message_count.at(c.id) == 0) continue;  // nothing to play
    const topics::Topic* known = topics::find(c.topic);
    // A replayed state or command in a live graph's partition would reach its controller or plant.
    if (known != nullptr && known->moves_robot && o.dds.graph != kReplayGraph && !o.force)
      throw std::invalid_argument(fmt::format("{} moves the robot: it is replayed into graph '{}' only with --force "
                                              "(or leave it out with --topics)", c.topic, o.dds.graph));
    chosen[c.id] = &c;
  }
  if (chosen.empty()) throw std::invalid_argument(fmt::format("{}: no topic to play", o.file));

  dds::Participant participant("trep_log_play", o.dds);
  std::map<std::uint16_t, PlayedTopic> played;
  for (const auto& [id, c] : chosen) {
    const std::string type = recorded_type(*c, info);
    if (type.empty()) throw std::invalid_argument(fmt::format("{}: channel {} has no recorded DDS type", o.file, c->topic));
    const topics::Topic* known = topics::find(c->topic);
    fdds::TypeSupport support(new inspect::RawPubSubType(type));
    PlayedTopic p;
    p.topic = c->topic;
    p.writer = participant.create_writer(c->topic, support, known != nullptr ? known->writer_profile : dds::kStreamWriterProfile,
                                         nullptr);
    played[id] = p;
  }
  // Discovery takes a moment: without the wait a reader started beside the replay misses its start.
  const auto wait_s = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(o.wait_for_readers_s));
  const WaitOutcome matched = wait_until(
      [&] {
        return std::all_of(played.begin(), played.end(), [](const auto& p) { return readers_of(p.second.writer) > 0; });
      },
      wait_s);
  if (matched == WaitOutcome::Shutdown) return 130;

  std::vector<mcap::Message> messages;
  mcap::read_file(o.file, [&](const mcap::Channel& c, const mcap::Message& m) {
    if (played.count(c.id)) messages.push_back(m);
  });
  std::stable_sort(messages.begin(), messages.end(),
                   [](const mcap::Message& a, const mcap::Message& b) { return a.log_time_ns < b.log_time_ns; });
  const auto start = Clock::now();
  const std::uint64_t first_ns = messages.empty() ? 0 : messages.front().log_time_ns;
  inspect::RawSample sample;
  bool interrupted = false;
  for (const mcap::Message& m : messages) {
    const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                 std::chrono::duration<double>(static_cast<double>(m.log_time_ns - first_ns) * 1e-9 / o.rate));
    const auto now = Clock::now();
    if (due > now && Shutdown::wait_for(due - now)) {
      interrupted = true;
      break;
    }
    if (Shutdown::requested()) {
      interrupted = true;
      break;
    }
    PlayedTopic& p = played.at(m.channel_id);
    sample.bytes = m.data;
    if (p.writer->write(&sample)) {
      ++p.written;
    } else {
      ++p.failed;
    }
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  std::uint64_t written = 0, failed = 0;
  for (auto& [id, p] : played) {
    p.writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1.0));  // the last samples reach the readers
    written += p.written;
    failed += p.failed;
    std::printf("trep-log play:   %-32s %8llu\n", p.topic.c_str(), static_cast<unsigned long long>(p.written));
    participant.delete_writer(p.writer);
  }
  std::printf("trep-log play: %llu of %zu messages to graph %s, domain %d in %.3f s (rate %g)%s\n",
              static_cast<unsigned long long>(written), messages.size(), o.dds.graph.c_str(), o.dds.domain_id, wall_s,
              o.rate, interrupted ? ", interrupted" : "");
  if (failed > 0) std::fprintf(stderr, "trep-log play: %llu writes failed\n", static_cast<unsigned long long>(failed));
  std::fflush(stdout);
  if (interrupted) return 130;
  return failed > 0 ? 1 : 0;
}

}  // namespace trep::log_tool
