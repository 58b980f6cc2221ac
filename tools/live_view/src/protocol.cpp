#include "trep/live_view/protocol.hpp"

#include <nlohmann/json.hpp>

#include <limits>
#include <stdexcept>

#include "trep/components/topics.hpp"

namespace trep::live_view {

using json = nlohmann::json;

std::vector<Channel> catalog_channels(const std::function<std::string(const std::string&)>& schema_of) {
  std::vector<Channel> channels;
  for (const topics::Topic* t : topics::all())
    channels.push_back({static_cast<std::uint32_t>(channels.size() + 1), t->name, t->type_name, schema_of(t->type_name),
                        t->role == topics::Role::Latched});
  return channels;
}

std::string server_info_json(const std::string& name, const std::string& session_id,
                             const std::map<std::string, std::string>& metadata) {
  return json{{"op", "serverInfo"},
              {"name", name},
              {"capabilities", json::array()},
              {"supportedEncodings", json::array()},
              {"metadata", metadata},
              {"sessionId", session_id}}
      .dump();
}

std::string advertise_json(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const Channel& c : channels)
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", "cdr"},
                    {"schemaName", c.type_name},
                    {"schema", c.schema},
                    {"schemaEncoding", "omgidl"}});
  return json{{"op", "advertise"}, {"channels", list}}.dump();
}

std::string status_json(StatusLevel level, const std::string& message) {
  return json{{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}}.dump();
}

std::vector<std::uint8_t> message_data_frame(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                                             const std::uint8_t* payload, std::size_t size) {
  std::vector<std::uint8_t> frame(kMessageDataHeaderBytes + size);
  frame[0] = kMessageDataOpcode;
  for (int i = 0; i < 4; ++i) frame[1 + i] = static_cast<std::uint8_t>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) frame[5 + i] = static_cast<std::uint8_t>(timestamp_ns >> (8 * i));
  if (size > 0) std::copy(payload, payload + size, frame.begin() + kMessageDataHeaderBytes);
  return frame;
}

namespace {
std::uint32_t id_field(const json& object, const char* key, const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end() || !it->is_number_unsigned() || it->get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument(where + ": '" + key + "' must be an integer in 0..4294967295");
  return it->get<std::uint32_t>();
}
const json& array_field(const json& object, const char* key, const std::string& op) {
  const auto it = object.find(key);
  if (it == object.end() || !it->is_array()) throw std::invalid_argument(op + ": '" + key + "' must be an array");
  return *it;
}
}  // namespace

ClientRequest parse_client_request(const std::string& text) {
  const json message = json::parse(text, nullptr, false);
  if (message.is_discarded()) throw std::invalid_argument("not a JSON message");
  if (!message.is_object() || !message.contains("op") || !message["op"].is_string())
    throw std::invalid_argument("a JSON object with a string 'op' expected");
  ClientRequest request;
  request.op = message["op"].get<std::string>();
  if (request.op == "subscribe") {
    for (const json& s : array_field(message, "subscriptions", request.op)) {
      if (!s.is_object()) throw std::invalid_argument("subscribe: each subscription must be an object");
      request.subscriptions.push_back({id_field(s, "id", "subscribe"), id_field(s, "channelId", "subscribe")});
    }
  } else if (request.op == "unsubscribe") {
    for (const json& id : array_field(message, "subscriptionIds", request.op)) {
      if (!id.is_number_unsigned() || id.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max())
        throw std::invalid_argument("unsubscribe: 'subscriptionIds' must hold integers in 0..4294967295");
      request.unsubscriptions.push_back(id.get<std::uint32_t>());
    }
  }
  return request;
}

}  // namespace trep::live_view
