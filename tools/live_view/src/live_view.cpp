#include "trep/live_view/live_view.hpp"

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <memory>

#include "trep/components/lifecycle.hpp"
#include "trep/components/shutdown.hpp"
#include "trep/components/topics.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/inspect/raw_type.hpp"

namespace trep::live_view {

namespace {

namespace fdds = eprosima::fastdds::dds;

std::uint64_t to_ns(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<std::uint64_t>(t.seconds()) * 1'000'000'000ull + t.nanosec();
}

// Hands every sample of one topic to the server, from Fast DDS's listener thread.
class ChannelForwarder : public fdds::DataReaderListener {
 public:
  ChannelForwarder(Server& server, const Channel& channel) : server_(server), channel_(channel) {}

  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++received_;
      // A latched topic keeps its newest sample per writer (trep/lifecycle has one per process).
      const std::string latch_key =
          channel_.latched ? std::string(reinterpret_cast<const char*>(&info.publication_handle.value[0]), 16) : "";
      server_.publish(channel_.id, to_ns(info.reception_timestamp), sample_.bytes.data(), sample_.bytes.size(), latch_key);
    }
  }
  std::uint64_t received() const { return received_; }

 private:
  Server& server_;
  const Channel& channel_;
  inspect::RawSample sample_;
  std::uint64_t received_ = 0;
};

}  // namespace

int run_live_view(const ServerOptions& options, const dds::DdsOptions& dds_options) {
  const std::vector<Channel> channels = catalog_channels([](const std::string& type) { return std::string(idl::schema_text(type)); });
  ServerOptions server_options = options;
  server_options.metadata = {{"graph", dds_options.graph},
                             {"dds_partition", dds::graph_partition(dds_options.graph)},
                             {"domain_id", std::to_string(dds_options.domain_id)}};
  Server server(channels, server_options);  // a port in use fails here, before any DDS starts

  dds::Participant participant("trep_live_view", dds_options);
  // Its own participant: this one's trep::ProcessStatus is the pass-through type.
  dds::Participant status_participant("trep_live_view", dds_options);
  lifecycle::Reporter lifecycle(status_participant, status_participant.name());
  std::vector<std::unique_ptr<ChannelForwarder>> forwarders;
  std::vector<fdds::DataReader*> readers;
  for (const Channel& channel : channels) {
    const topics::Topic& topic = *topics::find(channel.topic);
    // Streams best-effort: a reliable writer never waits for a viewer.
    const char* profile = topic.role == topics::Role::Stream ? dds::kStreamBestEffortReaderProfile : topic.reader_profile;
    forwarders.push_back(std::make_unique<ChannelForwarder>(server, channel));
    readers.push_back(participant.create_reader(channel.topic, fdds::TypeSupport(new inspect::RawPubSubType(channel.type_name)),
                                                profile, forwarders.back().get()));
  }
  const std::string url = fmt::format("ws://{}:{}", options.address.find(':') == std::string::npos
                                                         ? options.address
                                                         : "[" + options.address + "]",
                                      options.port);
  spdlog::info("live view: {} channels of graph {} on {} (Foxglove: Open connection, Foxglove WebSocket)", channels.size(),
               dds_options.graph, url);
  lifecycle.report(LifecycleState::LIFECYCLE_READY, fmt::format("serving {} channels on {}", channels.size(), url));
  Shutdown::wait();
  lifecycle.report(LifecycleState::LIFECYCLE_STOPPING, "closing the connections");
  for (fdds::DataReader* r : readers) participant.delete_reader(r);
  std::uint64_t received = 0;
  for (const auto& f : forwarders) received += f->received();
  const std::vector<ClientSummary> left = server.stop();
  for (const ClientSummary& s : left)
    spdlog::info("live view: client {} ({}) at stop: {} messages sent, {} dropped (queue full)", s.id, s.remote, s.sent,
                 s.dropped);
  lifecycle.report(LifecycleState::LIFECYCLE_FINISHED,
                   fmt::format("{} samples received, {} clients connected at the end", received, left.size()));
  return 0;
}

}  // namespace trep::live_view
