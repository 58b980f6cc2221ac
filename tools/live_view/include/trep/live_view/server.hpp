#pragma once
// The live view's WebSocket server (Foxglove protocol, foxglove.websocket.v1): it advertises its
// channels to every client, takes their subscriptions and forwards each published sample to the
// clients subscribed to its channel. publish() never waits for a socket: every client has a
// bounded queue that drops its oldest message when full (counted, and the client is told), and
// one I/O thread drains the queues into the sockets. websocketpp stays inside server.cpp.
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "trep/live_view/protocol.hpp"

namespace trep::live_view {

struct ServerOptions {
  std::string address = "127.0.0.1";  // IPv4 or IPv6 literal to listen on
  int port = 8765;
  std::size_t queue_messages = 1024;          // per client: messages waiting for its socket
  std::size_t socket_buffer_bytes = 1 << 20;  // per client: written but not yet sent by the socket
  std::string name = "trep_live_view";        // serverInfo's name
  std::map<std::string, std::string> metadata;  // serverInfo's metadata (graph, domain)
};

// What one client got, at its disconnect or at stop().
struct ClientSummary {
  std::uint64_t id = 0;
  std::string remote;
  std::uint64_t sent = 0, dropped = 0;
};

class Server {
 public:
  // Listens at once; throws std::runtime_error naming the address and port if it cannot (in use,
  // not an address of this machine).
  Server(std::vector<Channel> channels, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // One sample of `channel_id` received at `timestamp_ns`, queued for every subscribed client.
  // From any thread; never blocks on a socket. `latch_key` (a latched channel: its writer) keeps
  // the newest sample of that key for clients that subscribe later; "" keeps nothing.
  void publish(std::uint32_t channel_id, std::uint64_t timestamp_ns, const std::uint8_t* payload, std::size_t size,
               const std::string& latch_key = "");
  // Closes every connection and stops the I/O thread within about a second; idempotent.
  // Returns the clients connected when it was called (those that left earlier were logged at
  // their disconnect); the first call only.
  std::vector<ClientSummary> stop();

  std::size_t clients() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::live_view
