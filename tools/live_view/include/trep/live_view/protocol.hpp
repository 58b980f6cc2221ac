#pragma once
// The Foxglove WebSocket protocol (foxglove.websocket.v1, github.com/foxglove/ws-protocol
// docs/spec.md) as far as the live view speaks it: the server's JSON messages, the binary
// message-data frame, and the client's subscribe / unsubscribe requests. No socket here.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace trep::live_view {

inline constexpr const char* kSubprotocol = "foxglove.websocket.v1";
inline constexpr std::uint8_t kMessageDataOpcode = 0x01;
// Binary message-data header: opcode u8, subscription id u32 LE, timestamp u64 LE (ns).
inline constexpr std::size_t kMessageDataHeaderBytes = 1 + 4 + 8;

// One advertised channel: a DDS topic with its raw CDR payloads and its OMG IDL schema.
struct Channel {
  std::uint32_t id = 0;
  std::string topic;
  std::string type_name;  // schemaName, e.g. trep::PlantState
  std::string schema;     // the IDL text that defines type_name
  bool latched = false;   // its newest sample per writer is replayed to a new subscriber
};

// Every topic of the catalog (topics::all()), ids from 1 in catalog order, each with the IDL text
// `schema_of(type_name)` gives (idl::schema_text, the text the MCAP logger embeds) as its schema.
std::vector<Channel> catalog_channels(const std::function<std::string(const std::string&)>& schema_of);

enum class StatusLevel { Info = 0, Warning = 1, Error = 2 };

std::string server_info_json(const std::string& name, const std::string& session_id,
                             const std::map<std::string, std::string>& metadata);
std::string advertise_json(const std::vector<Channel>& channels);
std::string status_json(StatusLevel level, const std::string& message);

// The binary frame of one sample for one subscription.
std::vector<std::uint8_t> message_data_frame(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                                             const std::uint8_t* payload, std::size_t size);

struct Subscription {
  std::uint32_t id = 0;
  std::uint32_t channel_id = 0;
};
// A client's text message. Ops the live view does not offer are kept as `op` with nothing else.
struct ClientRequest {
  std::string op;  // "subscribe", "unsubscribe" or another op
  std::vector<Subscription> subscriptions;       // subscribe
  std::vector<std::uint32_t> unsubscriptions;    // unsubscribe: subscription ids
};
// Throws std::invalid_argument saying what is wrong (not JSON, no op, a bad field).
ClientRequest parse_client_request(const std::string& text);

}  // namespace trep::live_view
