#include "trep/hw_bridge/udp_link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace trep::hw_bridge {
namespace {

sockaddr_in to_sockaddr(const Endpoint& e) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(e.ipv4);
  a.sin_port = htons(e.port);
  return a;
}

Endpoint from_sockaddr(const sockaddr_in& a) { return {ntohl(a.sin_addr.s_addr), ntohs(a.sin_port)}; }

}  // namespace

std::string Endpoint::to_string() const {
  return fmt::format("{}.{}.{}.{}:{}", ipv4 >> 24, (ipv4 >> 16) & 0xFF, (ipv4 >> 8) & 0xFF, ipv4 & 0xFF, port);
}

Endpoint parse_endpoint(const std::string& text) {
  const auto fail = [&] {
    throw std::invalid_argument(fmt::format("expected HOST:PORT (e.g. 127.0.0.1:30500), got '{}'", text));
  };
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) fail();
  const std::string host = text.substr(0, colon);
  const std::string port_text = text.substr(colon + 1);
  if (port_text.find_first_not_of("0123456789") != std::string::npos || port_text.size() > 5) fail();
  const unsigned long port = std::stoul(port_text);
  if (port > 65535) fail();
  in_addr addr{};
  if (host == "localhost") {
    addr.s_addr = htonl(INADDR_LOOPBACK);
  } else if (inet_pton(AF_INET, host.c_str(), &addr) != 1) {
    fail();
  }
  return {ntohl(addr.s_addr), static_cast<std::uint16_t>(port)};
}

UdpLink::UdpLink(const Endpoint& local, bool allow_remote) {
  if (!allow_remote && !local.is_loopback())
    throw std::runtime_error(fmt::format("refusing to bind UDP {}: not a loopback address", local.to_string()));
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(fmt::format("cannot open a UDP socket: {}", std::strerror(errno)));
  const sockaddr_in addr = to_sockaddr(local);
  if (bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int err = errno;
    close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("cannot bind UDP {}: {}", local.to_string(), std::strerror(err)));
  }
  sockaddr_in bound{};
  socklen_t size = sizeof bound;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &size);
  local_ = from_sockaddr(bound);
}

UdpLink::~UdpLink() {
  if (fd_ >= 0) close(fd_);
}

UdpLink::UdpLink(UdpLink&& other) noexcept : fd_(other.fd_), local_(other.local_), last_errno_(other.last_errno_) {
  other.fd_ = -1;
}

UdpLink& UdpLink::operator=(UdpLink&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) close(fd_);
    fd_ = other.fd_;
    local_ = other.local_;
    last_errno_ = other.last_errno_;
    other.fd_ = -1;
  }
  return *this;
}

bool UdpLink::send(const Endpoint& to, const std::uint8_t* data, std::size_t len) noexcept {
  const sockaddr_in addr = to_sockaddr(to);
  const ssize_t n = sendto(fd_, data, len, 0, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (n == static_cast<ssize_t>(len)) return true;
  last_errno_ = n < 0 ? errno : EMSGSIZE;
  return false;
}

ReceiveStatus UdpLink::receive(std::uint8_t* buffer, std::size_t capacity, Datagram& out,
                               std::chrono::nanoseconds timeout) noexcept {
  for (;;) {
    sockaddr_in from{};
    socklen_t size = sizeof from;
    // MSG_TRUNC: the return value is the datagram's real length, so oversized ones are visible.
    const ssize_t n = recvfrom(fd_, buffer, capacity, MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &size);
    if (n >= 0) {
      out.length = static_cast<std::size_t>(n);
      out.from = from_sockaddr(from);
      return ReceiveStatus::packet;
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      last_errno_ = errno;
      return ReceiveStatus::error;
    }
    if (timeout <= std::chrono::nanoseconds::zero() || !wait_readable(timeout)) return ReceiveStatus::timeout;
    timeout = std::chrono::nanoseconds::zero();  // readable now: one more non-blocking read
  }
}

bool UdpLink::wait_readable(std::chrono::nanoseconds timeout) noexcept {
  if (timeout < std::chrono::nanoseconds::zero()) timeout = std::chrono::nanoseconds::zero();
  pollfd pfd{fd_, POLLIN, 0};
  const auto s = std::chrono::duration_cast<std::chrono::seconds>(timeout);
  const timespec ts{static_cast<time_t>(s.count()), static_cast<long>((timeout - s).count())};
  const int r = ppoll(&pfd, 1, &ts, nullptr);
  if (r < 0 && errno != EINTR) last_errno_ = errno;
  return r > 0 && (pfd.revents & POLLIN) != 0;
}

std::string UdpLink::last_error() const { return std::strerror(last_errno_); }

}  // namespace trep::hw_bridge
