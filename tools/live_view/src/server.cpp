// The only translation unit that includes websocketpp (standalone asio: ASIO_STANDALONE is set
// for this file by CMake): ~13 s to compile, so nothing else sees it.
#include "trep/live_view/server.hpp"

#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <unistd.h>

#include "trep/live_view/bounded_queue.hpp"

namespace trep::live_view {

namespace {

using WsServer = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;
using Frame = std::vector<std::uint8_t>;

// A queue is drained this long after its first new message, so that one wake-up of the I/O thread
// carries a batch (a lockstep run publishes ~12,000 samples a second: a wake-up each cost the loop
// ~10 % on 2 cores); a viewer draws at ~60 Hz.
constexpr auto kBatch = std::chrono::milliseconds(5);
// How often a client's queue is tried again while its socket still holds socket_buffer_bytes.
constexpr long kRetryMs = 2;
// At most one "messages dropped" status per client per this period.
constexpr auto kDropNoticePeriod = std::chrono::seconds(1);
// stop(): the close handshakes get this long before the I/O thread is stopped outright.
constexpr auto kStopGrace = std::chrono::milliseconds(1000);
constexpr long kCloseHandshakeMs = 500;

struct Client {
  Client(std::uint64_t client_id, Handle handle, std::string remote_endpoint, std::size_t capacity)
      : id(client_id), hdl(std::move(handle)), remote(std::move(remote_endpoint)), queue(capacity) {}
  const std::uint64_t id;
  const Handle hdl;
  const std::string remote;
  // Guards everything below: the DDS threads push, the I/O thread subscribes and drains.
  std::mutex mutex;
  std::map<std::uint32_t, std::uint32_t> subscription_of_channel;  // channel id -> subscription id
  BoundedQueue<Frame> queue;
  bool drain_scheduled = false;  // a drain is posted or a retry timer runs: no second one
  std::uint64_t sent = 0;
  std::uint64_t dropped_told = 0;  // drops the client was told about
  std::chrono::steady_clock::time_point last_drop_notice{};

  ClientSummary summary() {
    std::lock_guard<std::mutex> lock(mutex);
    return {id, remote, sent, queue.dropped()};
  }
};

struct LatchedSample {
  std::uint64_t timestamp_ns = 0;
  std::vector<std::uint8_t> payload;
};

void log_summary(const ClientSummary& s, const char* when) {
  spdlog::info("live view: client {} ({}) {}: {} messages sent, {} dropped (queue full)", s.id, s.remote, when, s.sent,
               s.dropped);
}

}  // namespace

struct Server::Impl {
  Impl(std::vector<Channel> channel_list, ServerOptions opts) : channels(std::move(channel_list)), options(std::move(opts)) {
    for (const Channel& c : channels) channel_index.emplace(c.id, &c);
    ws.clear_access_channels(websocketpp::log::alevel::all);
    ws.clear_error_channels(websocketpp::log::elevel::all);  // failures are reported by our handlers
    std::error_code ec;
    ws.init_asio(ec);
    if (ec) throw std::runtime_error("cannot set up the WebSocket server: " + ec.message());
    ws.set_reuse_addr(true);  // a restart binds again while the last run's sockets sit in TIME_WAIT
    ws.set_validate_handler([this](Handle h) { return validate(h); });
    ws.set_open_handler([this](Handle h) { opened(h); });
    ws.set_close_handler([this](Handle h) { closed(h); });
    ws.set_fail_handler([this](Handle h) { closed(h); });
    ws.set_message_handler([this](Handle h, WsServer::message_ptr m) { received(h, m); });

    const std::string where = fmt::format("{}:{}", options.address, options.port);
    const asio::ip::address address = asio::ip::make_address(options.address, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot listen on {}: not an IP address", where));
    ws.listen(asio::ip::tcp::endpoint(address, static_cast<unsigned short>(options.port)), ec);
    if (ec) throw std::runtime_error(fmt::format("cannot listen on {}: {}", where, ec.message()));
    ws.start_accept(ec);
    if (ec) throw std::runtime_error(fmt::format("cannot accept connections on {}: {}", where, ec.message()));
    thread = std::thread([this] { run(); });
  }

  void run() {
    // A handler's exception must not end the process through std::terminate: log it, go on.
    for (;;) {
      try {
        ws.run();
        break;
      } catch (const std::exception& e) {
        spdlog::error("live view: {}", e.what());
      }
    }
    io_done.set_value();
  }

  bool validate(Handle h) {
    WsServer::connection_ptr con = ws.get_con_from_hdl(h);
    for (const std::string& p : con->get_requested_subprotocols()) {
      if (p == kSubprotocol) {
        con->select_subprotocol(p);
        return true;
      }
    }
    spdlog::warn("live view: refused a connection from {} without the subprotocol {}", con->get_remote_endpoint(), kSubprotocol);
    return false;
  }

  void opened(Handle h) {
    WsServer::connection_ptr con = ws.get_con_from_hdl(h);
    con->set_close_handshake_timeout(kCloseHandshakeMs);
    auto client = std::make_shared<Client>(++next_client_id, h, con->get_remote_endpoint(), options.queue_messages);
    {
      std::lock_guard<std::mutex> lock(clients_mutex);
      clients.emplace(h, client);
    }
    spdlog::info("live view: client {} connected from {}", client->id, client->remote);
    send_text(h, server_info_json(options.name, session_id, options.metadata));
    send_text(h, advertise_json(channels));
  }

  void closed(Handle h) {
    std::shared_ptr<Client> client;
    {
      std::lock_guard<std::mutex> lock(clients_mutex);
      const auto it = clients.find(h);
      if (it == clients.end()) return;  // a refused handshake never opened
      client = it->second;
      clients.erase(it);
      // Closed by stop(): stop() hands its summary over.
      if (stopping.load()) {
        closed_by_stop.push_back(client->summary());
        return;
      }
    }
    log_summary(client->summary(), "disconnected");
  }

  void received(Handle h, const WsServer::message_ptr& message) {
    std::shared_ptr<Client> client = find(h);
    if (!client) return;
    if (message->get_opcode() != websocketpp::frame::opcode::text) {
      send_text(h, status_json(StatusLevel::Error, "this server accepts no client messages (no clientPublish capability)"));
      return;
    }
    ClientRequest request;
    try {
      request = parse_client_request(message->get_payload());
    } catch (const std::invalid_argument& e) {
      send_text(h, status_json(StatusLevel::Error, std::string("bad request: ") + e.what()));
      return;
    }
    if (request.op == "subscribe") {
      subscribe(*client, request.subscriptions);
    } else if (request.op == "unsubscribe") {
      unsubscribe(*client, request.unsubscriptions);
    } else {
      send_text(h, status_json(StatusLevel::Error, "unsupported operation '" + request.op + "'"));
    }
  }

  void subscribe(Client& client, const std::vector<Subscription>& subscriptions) {
    std::vector<std::string> problems;
    {
      std::lock_guard<std::mutex> clients_lock(clients_mutex);  // the latched samples, and publish()'s order of locks
      std::lock_guard<std::mutex> lock(client.mutex);
      for (const Subscription& s : subscriptions) {
        if (!channel_index.count(s.channel_id)) {
          problems.push_back(fmt::format("subscription {}: no channel {}", s.id, s.channel_id));
          continue;
        }
        bool id_taken = false;
        for (const auto& [channel, id] : client.subscription_of_channel) id_taken = id_taken || id == s.id;
        if (id_taken || client.subscription_of_channel.count(s.channel_id)) {
          problems.push_back(fmt::format("subscription {}: the id or channel {} is subscribed already", s.id, s.channel_id));
          continue;
        }
        client.subscription_of_channel.emplace(s.channel_id, s.id);
        // A latched topic's newest samples: what a DDS late joiner would get.
        if (const auto latched = latched_samples.find(s.channel_id); latched != latched_samples.end())
          for (const auto& [key, sample] : latched->second)
            client.queue.push(message_data_frame(s.id, sample.timestamp_ns, sample.payload.data(), sample.payload.size()));
      }
      schedule_drain(client);
    }
    for (const std::string& p : problems) send_text(client.hdl, status_json(StatusLevel::Error, p));
  }

  void unsubscribe(Client& client, const std::vector<std::uint32_t>& ids) {
    std::lock_guard<std::mutex> lock(client.mutex);
    for (std::uint32_t id : ids)
      for (auto it = client.subscription_of_channel.begin(); it != client.subscription_of_channel.end(); ++it)
        if (it->second == id) {
          client.subscription_of_channel.erase(it);
          break;
        }
  }

  void publish(std::uint32_t channel_id, std::uint64_t timestamp_ns, const std::uint8_t* payload, std::size_t size,
               const std::string& latch_key) {
    if (stopping.load()) return;
    std::lock_guard<std::mutex> clients_lock(clients_mutex);
    if (!latch_key.empty()) latched_samples[channel_id][latch_key] = {timestamp_ns, {payload, payload + size}};
    for (auto& [hdl, client] : clients) {
      std::lock_guard<std::mutex> lock(client->mutex);
      const auto subscription = client->subscription_of_channel.find(channel_id);
      if (subscription == client->subscription_of_channel.end()) continue;
      client->queue.push(message_data_frame(subscription->second, timestamp_ns, payload, size));
      schedule_drain(*client);
    }
  }

  // Under client.mutex: arms one drain, kBatch from now, unless one is pending.
  void schedule_drain(Client& client) {
    if (client.drain_scheduled || client.queue.empty()) return;
    client.drain_scheduled = true;
    auto timer = std::make_shared<asio::steady_timer>(ws.get_io_service(), kBatch);
    timer->async_wait([this, h = client.hdl, timer](const std::error_code& ec) {
      if (!ec) drain(h);
    });
  }

  // On the I/O thread: moves queued frames into the socket while it holds less than
  // socket_buffer_bytes; the rest waits (and the oldest are dropped if more arrive).
  void drain(const Handle& h) {
    std::shared_ptr<Client> client = find(h);
    if (!client) return;
    std::error_code ec;
    WsServer::connection_ptr con = ws.get_con_from_hdl(h, ec);
    if (!con || con->get_state() != websocketpp::session::state::open) return;
    std::vector<Frame> frames;
    std::string drop_notice;
    bool more = false;
    {
      std::lock_guard<std::mutex> lock(client->mutex);
      std::size_t buffered = con->get_buffered_amount();
      while (!client->queue.empty() && buffered < options.socket_buffer_bytes) {
        frames.push_back(client->queue.pop());
        buffered += frames.back().size();
      }
      client->sent += frames.size();
      more = !client->queue.empty();
      client->drain_scheduled = more;
      const auto now = std::chrono::steady_clock::now();
      const std::uint64_t dropped = client->queue.dropped();
      if (dropped > client->dropped_told && now - client->last_drop_notice >= kDropNoticePeriod) {
        drop_notice = fmt::format("{} messages dropped so far: this connection is slower than the graph (queue of {})",
                                  dropped, client->queue.capacity());
        client->dropped_told = dropped;
        client->last_drop_notice = now;
      }
    }
    for (const Frame& f : frames) {
      ws.send(h, f.data(), f.size(), websocketpp::frame::opcode::binary, ec);
      if (ec) return;  // the connection is closing: its close handler forgets it
    }
    if (!drop_notice.empty()) send_text(h, status_json(StatusLevel::Warning, drop_notice));
    if (more) ws.set_timer(kRetryMs, [this, h](const std::error_code& ec) {
      if (!ec) drain(h);
    });
  }

  void send_text(const Handle& h, const std::string& text) {
    std::error_code ec;
    ws.send(h, text, websocketpp::frame::opcode::text, ec);
  }

  std::shared_ptr<Client> find(const Handle& h) {
    std::lock_guard<std::mutex> lock(clients_mutex);
    const auto it = clients.find(h);
    return it == clients.end() ? nullptr : it->second;
  }

  std::vector<ClientSummary> stop() {
    if (stopping.exchange(true)) return {};
    asio::post(ws.get_io_service(), [this] {
      std::error_code ec;
      ws.stop_listening(ec);
      std::lock_guard<std::mutex> lock(clients_mutex);
      for (const auto& [hdl, client] : clients) ws.close(hdl, websocketpp::close::status::going_away, "live view stopping", ec);
    });
    // run() returns once the listener and every connection are closed; a client that does not
    // answer the close handshake is cut off.
    if (io_done_future.wait_for(kStopGrace) != std::future_status::ready) ws.stop();
    if (thread.joinable()) thread.join();
    std::lock_guard<std::mutex> lock(clients_mutex);
    std::vector<ClientSummary> left = closed_by_stop;
    for (const auto& [hdl, client] : clients) left.push_back(client->summary());
    clients.clear();
    return left;
  }

  const std::vector<Channel> channels;
  std::map<std::uint32_t, const Channel*> channel_index;
  const ServerOptions options;
  const std::string session_id = fmt::format("{}-{}", ::getpid(), std::chrono::system_clock::now().time_since_epoch().count());
  WsServer ws;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> next_client_id{0};
  mutable std::mutex clients_mutex;  // before any client's mutex
  std::map<Handle, std::shared_ptr<Client>, std::owner_less<Handle>> clients;
  std::map<std::uint32_t, std::map<std::string, LatchedSample>> latched_samples;  // channel -> key -> newest
  std::vector<ClientSummary> closed_by_stop;
  std::promise<void> io_done;
  std::future<void> io_done_future = io_done.get_future();
  std::thread thread;
};

Server::Server(std::vector<Channel> channels, ServerOptions options)
    : impl_(std::make_unique<Impl>(std::move(channels), std::move(options))) {}

Server::~Server() {
  for (const ClientSummary& s : stop()) log_summary(s, "at stop");
}

void Server::publish(std::uint32_t channel_id, std::uint64_t timestamp_ns, const std::uint8_t* payload, std::size_t size,
                     const std::string& latch_key) {
  impl_->publish(channel_id, timestamp_ns, payload, size, latch_key);
}

std::vector<ClientSummary> Server::stop() { return impl_->stop(); }

std::size_t Server::clients() const {
  std::lock_guard<std::mutex> lock(impl_->clients_mutex);
  return impl_->clients.size();
}

}  // namespace trep::live_view
