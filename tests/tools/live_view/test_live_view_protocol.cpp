// The live view's protocol pieces without a socket: the channels it advertises (the catalog, the
// logger's IDL text), the binary message-data frame, the client's requests, the bounded queue.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "trep/components/topics.hpp"
#include "trep/live_view/bounded_queue.hpp"
#include "trep/live_view/protocol.hpp"

using namespace trep::live_view;
using nlohmann::json;

TEST(LiveViewProtocol, AdvertisesEveryCatalogTopicWithItsIdlSchema) {
  const std::vector<Channel> channels =
      catalog_channels([](const std::string& type) { return "schema of " + type; });
  ASSERT_EQ(channels.size(), trep::topics::all().size());
  const json advertise = json::parse(advertise_json(channels));
  EXPECT_EQ(advertise.at("op"), "advertise");
  ASSERT_EQ(advertise.at("channels").size(), channels.size());
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const json& c = advertise.at("channels").at(i);
    EXPECT_EQ(c.at("id").get<std::uint32_t>(), i + 1);
    EXPECT_EQ(c.at("topic"), trep::topics::all()[i]->name);
    EXPECT_EQ(c.at("schemaName"), trep::topics::all()[i]->type_name);
    EXPECT_EQ(c.at("encoding"), "cdr");
    EXPECT_EQ(c.at("schemaEncoding"), "omgidl");
    EXPECT_EQ(c.at("schema"), "schema of " + std::string(trep::topics::all()[i]->type_name));
    EXPECT_EQ(channels[i].latched, trep::topics::all()[i]->role == trep::topics::Role::Latched) << c.at("topic");
  }
  EXPECT_FALSE(channels.front().latched);  // trep/plant/state streams
  EXPECT_EQ(channels.back().topic, "trep/viz/scene");
  EXPECT_FALSE(channels.back().latched);
}

TEST(LiveViewProtocol, MessageDataFrameIsOpcodeSubscriptionTimestampPayloadLittleEndian) {
  const std::uint8_t payload[] = {0x00, 0x01, 0x00, 0x00, 0xab};
  const std::vector<std::uint8_t> frame = message_data_frame(0x04030201u, 0x0807060504030201ull, payload, sizeof payload);
  const std::vector<std::uint8_t> expected = {0x01, 0x01, 0x02, 0x03, 0x04, 0x01, 0x02, 0x03, 0x04,
                                              0x05, 0x06, 0x07, 0x08, 0x00, 0x01, 0x00, 0x00, 0xab};
  EXPECT_EQ(frame, expected);
}

TEST(LiveViewProtocol, ServerInfoAndStatusAreTheSpecsJson) {
  const json info = json::parse(server_info_json("trep_live_view", "s1", {{"graph", "g"}}));
  EXPECT_EQ(info.at("op"), "serverInfo");
  EXPECT_EQ(info.at("name"), "trep_live_view");
  EXPECT_TRUE(info.at("capabilities").empty());
  EXPECT_EQ(info.at("metadata").at("graph"), "g");
  EXPECT_EQ(info.at("sessionId"), "s1");
  const json status = json::parse(status_json(StatusLevel::Warning, "slow"));
  EXPECT_EQ(status, (json{{"op", "status"}, {"level", 1}, {"message", "slow"}}));
}

TEST(LiveViewProtocol, ParsesSubscribeAndUnsubscribe) {
  const ClientRequest sub = parse_client_request(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1},{"id":7,"channelId":8}]})");
  EXPECT_EQ(sub.op, "subscribe");
  ASSERT_EQ(sub.subscriptions.size(), 2u);
  EXPECT_EQ(sub.subscriptions[1].id, 7u);
  EXPECT_EQ(sub.subscriptions[1].channel_id, 8u);
  const ClientRequest unsub = parse_client_request(R"({"op":"unsubscribe","subscriptionIds":[0,7]})");
  EXPECT_EQ(unsub.unsubscriptions, (std::vector<std::uint32_t>{0, 7}));
  EXPECT_EQ(parse_client_request(R"({"op":"getParameters","parameterNames":[]})").op, "getParameters");
}

TEST(LiveViewProtocol, RejectsMalformedRequestsSayingWhy) {
  auto why = [](const std::string& text) {
    try {
      parse_client_request(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(why("{not json"), "not a JSON message");
  EXPECT_EQ(why("[1,2]"), "a JSON object with a string 'op' expected");
  EXPECT_EQ(why(R"({"op":"subscribe"})"), "subscribe: 'subscriptions' must be an array");
  EXPECT_EQ(why(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})"),
            "subscribe: 'id' must be an integer in 0..4294967295");
  EXPECT_EQ(why(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":4294967296}]})"),
            "subscribe: 'channelId' must be an integer in 0..4294967295");
  EXPECT_EQ(why(R"({"op":"unsubscribe","subscriptionIds":["1"]})"),
            "unsubscribe: 'subscriptionIds' must hold integers in 0..4294967295");
}

TEST(LiveViewBoundedQueue, DropsTheOldestWhenFullAndCountsIt) {
  BoundedQueue<int> queue(3);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(queue.push(i));
  EXPECT_TRUE(queue.push(3));
  EXPECT_TRUE(queue.push(4));
  EXPECT_EQ(queue.size(), 3u);
  EXPECT_EQ(queue.dropped(), 2u);
  EXPECT_EQ(queue.pop(), 2);  // 0 and 1 went first
  EXPECT_EQ(queue.pop(), 3);
  EXPECT_EQ(queue.pop(), 4);
  EXPECT_TRUE(queue.empty());
  EXPECT_THROW(BoundedQueue<int>(0), std::invalid_argument);
}
