// The live view's server on a loopback socket, with a hand-made WebSocket client (RFC 6455 by
// hand, so that it can stop reading): a client that reads nothing never slows publish(), its
// oldest messages are dropped and counted; a client that vanishes mid-stream is forgotten.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "trep/live_view/protocol.hpp"
#include "trep/live_view/server.hpp"

using namespace trep::live_view;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kPortSlow = 18795;
constexpr int kPortGone = 18796;

class RawClient {
 public:
  explicit RawClient(int port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) throw std::runtime_error("connect");
    const std::string request =
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
    send_all(request);
    std::string response;
    while (response.find("\r\n\r\n") == std::string::npos) response += static_cast<char>(read_byte());
    response_ = response;
  }
  ~RawClient() {
    if (fd_ >= 0) close(fd_);
  }
  const std::string& handshake_response() const { return response_; }

  // A masked text frame (client frames must be masked; a zero mask leaves the bytes as they are).
  void send_text(const std::string& text) {
    if (text.size() >= 126) throw std::invalid_argument("short frames only");
    std::string frame = {static_cast<char>(0x81), static_cast<char>(0x80 | text.size()), 0, 0, 0, 0};
    send_all(frame + text);
  }
  // The next frame: opcode and payload (server frames are not masked).
  std::pair<int, std::vector<std::uint8_t>> read_frame() {
    const int first = read_byte();
    std::uint64_t length = read_byte() & 0x7f;
    if (length == 126) length = (static_cast<std::uint64_t>(read_byte()) << 8) | read_byte();
    if (length == 127) {
      length = 0;
      for (int i = 0; i < 8; ++i) length = (length << 8) | read_byte();
    }
    std::vector<std::uint8_t> payload(length);
    for (auto& b : payload) b = static_cast<std::uint8_t>(read_byte());
    return {first & 0x0f, payload};
  }
  // Gone at once, without a close handshake (RST).
  void vanish() {
    linger hard{1, 0};
    setsockopt(fd_, SOL_SOCKET, SO_LINGER, &hard, sizeof hard);
    close(fd_);
    fd_ = -1;
  }

 private:
  void send_all(const std::string& bytes) {
    if (::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(bytes.size()))
      throw std::runtime_error("send");
  }
  int read_byte() {
    std::uint8_t b = 0;
    if (recv(fd_, &b, 1, 0) != 1) throw std::runtime_error("the connection closed");
    return b;
  }
  int fd_;
  std::string response_;
};

std::vector<Channel> one_channel() { return {{1, "trep/plant/state", "trep::PlantState", "module trep {};", false}}; }

// Subscribes `client` to channel 1 as subscription 5 and waits until a published sample comes back.
void subscribe_and_wait(Server& server, RawClient& client) {
  client.send_text(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":1}]})");
  const std::uint8_t probe[] = {0x00, 0x01, 0x00, 0x00};
  std::atomic<bool> got{false};
  std::thread publisher([&] {
    for (int i = 0; i < 200 && !got; ++i) {
      server.publish(1, 42, probe, sizeof probe);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  while (!got) {
    const auto [opcode, payload] = client.read_frame();
    got = opcode == 2 && payload.size() == kMessageDataHeaderBytes + sizeof probe && payload[0] == kMessageDataOpcode &&
          payload[1] == 5;
  }
  publisher.join();
}

}  // namespace

TEST(LiveViewServer, AClientThatStopsReadingNeverSlowsPublishAndLosesTheOldest) {
  ServerOptions options;
  options.port = kPortSlow;
  options.queue_messages = 64;
  Server server(one_channel(), options);
  RawClient client(kPortSlow);
  EXPECT_NE(client.handshake_response().find("101"), std::string::npos) << client.handshake_response();
  EXPECT_NE(client.handshake_response().find("Sec-WebSocket-Protocol: foxglove.websocket.v1"), std::string::npos);
  const auto [info_opcode, info] = client.read_frame();
  EXPECT_EQ(info_opcode, 1);
  EXPECT_EQ(nlohmann::json::parse(info).at("op"), "serverInfo");
  const auto [advertise_opcode, advertise] = client.read_frame();
  EXPECT_EQ(nlohmann::json::parse(advertise).at("channels").at(0).at("topic"), "trep/plant/state");
  subscribe_and_wait(server, client);

  // From here the client reads nothing: 64 KiB samples fill the socket, then its queue.
  const std::vector<std::uint8_t> sample(64 * 1024, 0xab);
  constexpr int kSamples = 3000;  // ~200 MB, far beyond the socket's buffers
  Clock::duration slowest{};
  const auto t0 = Clock::now();
  for (int i = 0; i < kSamples; ++i) {
    const auto before = Clock::now();
    server.publish(1, static_cast<std::uint64_t>(i), sample.data(), sample.size());
    slowest = std::max(slowest, Clock::now() - before);
  }
  const double total_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_LT(slowest, std::chrono::milliseconds(50)) << "a publish waited for the socket";
  EXPECT_LT(total_s, 10.0);
  const std::vector<ClientSummary> left = server.stop();
  ASSERT_EQ(left.size(), 1u);
  EXPECT_GT(left[0].dropped, 0u);
  EXPECT_LT(left[0].sent, static_cast<std::uint64_t>(kSamples));
  EXPECT_LE(left[0].sent + left[0].dropped, static_cast<std::uint64_t>(kSamples) + 200) << "only what was published";
}

TEST(LiveViewServer, AClientThatVanishesMidStreamIsForgotten) {
  ServerOptions options;
  options.port = kPortGone;
  Server server(one_channel(), options);
  {
    RawClient client(kPortGone);
    client.read_frame();
    client.read_frame();
    subscribe_and_wait(server, client);
    ASSERT_EQ(server.clients(), 1u);
    const std::vector<std::uint8_t> sample(1000, 0x01);
    for (int i = 0; i < 100; ++i) server.publish(1, 1, sample.data(), sample.size());
    client.vanish();
    for (int i = 0; i < 1000; ++i) server.publish(1, 1, sample.data(), sample.size());
  }
  for (int i = 0; i < 200 && server.clients() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server.clients(), 0u);
  // And the next one is served as the first was.
  RawClient next(kPortGone);
  EXPECT_EQ(nlohmann::json::parse(next.read_frame().second).at("op"), "serverInfo");
  EXPECT_TRUE(server.stop().size() <= 1u);
}

TEST(LiveViewServer, APortInUseThrowsNamingIt) {
  ServerOptions options;
  options.port = kPortGone + 100;
  Server first(one_channel(), options);
  try {
    Server second(one_channel(), options);
    FAIL() << "a second server listened on the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen on 127.0.0.1:" + std::to_string(options.port)), std::string::npos)
        << e.what();
  }
}
