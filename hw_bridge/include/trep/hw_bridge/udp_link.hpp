#pragma once
// A thin non-blocking IPv4 UDP endpoint for the device protocol: bind, send to a peer, receive with
// a timeout. Opening throws with the errno text; send and receive never throw or allocate.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

namespace trep::hw_bridge {

struct Endpoint {
  std::uint32_t ipv4 = 0x7F000001;  // host byte order; 127.0.0.1
  std::uint16_t port = 0;

  bool is_loopback() const { return (ipv4 >> 24) == 127; }
  std::string to_string() const;  // "127.0.0.1:30500"
  friend bool operator==(const Endpoint& a, const Endpoint& b) { return a.ipv4 == b.ipv4 && a.port == b.port; }
  friend bool operator!=(const Endpoint& a, const Endpoint& b) { return !(a == b); }
};

// "host:port" with a dotted IPv4 address or "localhost"; port 0..65535. Throws
// std::invalid_argument "expected HOST:PORT (e.g. 127.0.0.1:30500), got 'x'".
Endpoint parse_endpoint(const std::string& text);

enum class ReceiveStatus { packet, timeout, error };

struct Datagram {
  std::size_t length = 0;  // the datagram's full length; more than the buffer means it was cut
  Endpoint from;
};

class UdpLink {
 public:
  // Binds `local` (port 0: an ephemeral port, see local()). Loopback only unless allow_remote:
  // this stack never leaves the machine by default. Throws std::runtime_error
  // "cannot bind UDP 127.0.0.1:30501: Address already in use".
  explicit UdpLink(const Endpoint& local, bool allow_remote = false);
  ~UdpLink();
  UdpLink(UdpLink&& other) noexcept;
  UdpLink& operator=(UdpLink&& other) noexcept;
  UdpLink(const UdpLink&) = delete;
  UdpLink& operator=(const UdpLink&) = delete;

  const Endpoint& local() const { return local_; }
  int fd() const { return fd_; }

  // One datagram, without blocking; false when the kernel refused it (errno kept in last_errno()).
  // Real-time safe.
  bool send(const Endpoint& to, const std::uint8_t* data, std::size_t len) noexcept;
  // Answers where `received` came from (the bridge's reply to each sensor packet). Real-time safe.
  bool reply(const Datagram& received, const std::uint8_t* data, std::size_t len) noexcept {
    return send(received.from, data, len);
  }
  // Waits up to `timeout` (0: just look) for one datagram; `out.length` is its full length even
  // when it did not fit into `capacity`. A signal ends the wait early as a timeout. Real-time safe.
  ReceiveStatus receive(std::uint8_t* buffer, std::size_t capacity, Datagram& out,
                        std::chrono::nanoseconds timeout) noexcept;
  // Waits up to `timeout` until a datagram can be read (true) or not (timeout, signal). Real-time safe.
  bool wait_readable(std::chrono::nanoseconds timeout) noexcept;
  int last_errno() const { return last_errno_; }
  std::string last_error() const;  // strerror of last_errno()

 private:
  int fd_ = -1;
  Endpoint local_;
  int last_errno_ = 0;
};

}  // namespace trep::hw_bridge
