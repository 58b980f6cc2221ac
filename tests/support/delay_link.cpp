// trep_delay_link: a link delay in user space, for the multi-host tests on a kernel without
// sch_netem. Every Ethernet frame that arrives on one interface leaves by the other one after the
// delay, in order, both ways; run it in a network namespace between two veth pairs.
#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <algorithm>
#include <cstring>
#include <deque>
#include <iostream>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "trep/components/command_line.hpp"

namespace {

using Clock = std::chrono::steady_clock;

std::atomic<bool> stop_requested{false};

void on_signal(int) { stop_requested = true; }

// A raw socket on `interface` that sees every frame arriving on it (not the ones it sends).
int open_interface(const std::string& interface) {
  const unsigned index = if_nametoindex(interface.c_str());
  if (index == 0) throw std::runtime_error("no interface '" + interface + "'");
  const int fd = socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
  if (fd < 0) throw std::runtime_error(std::string("a raw socket needs CAP_NET_RAW: ") + std::strerror(errno));
  sockaddr_ll address{};
  address.sll_family = AF_PACKET;
  address.sll_protocol = htons(ETH_P_ALL);
  address.sll_ifindex = static_cast<int>(index);
  if (bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0)
    throw std::runtime_error("bind to '" + interface + "': " + std::strerror(errno));
  packet_mreq promiscuous{};
  promiscuous.mr_ifindex = static_cast<int>(index);
  promiscuous.mr_type = PACKET_MR_PROMISC;
  const int one = 1;
  if (setsockopt(fd, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &promiscuous, sizeof promiscuous) != 0 ||
      setsockopt(fd, SOL_PACKET, PACKET_IGNORE_OUTGOING, &one, sizeof one) != 0)
    throw std::runtime_error("'" + interface + "': " + std::strerror(errno));
  return fd;
}

struct Frame {
  Clock::time_point due;
  std::vector<unsigned char> bytes;
};

struct Direction {
  int in = -1, out = -1;
  std::uint64_t forwarded = 0, send_failures = 0;
  std::chrono::nanoseconds late_sum{0}, late_max{0};  // sent after the due time, by how much
};

// Takes what arrives on `d.in`, sends it on `d.out` once due; until a stop is requested.
void forward(Direction& d, std::chrono::microseconds delay) {
  std::deque<Frame> queue;
  std::vector<unsigned char> buffer(65536);
  while (!stop_requested) {
    const Clock::time_point now = Clock::now();
    while (!queue.empty() && queue.front().due <= now) {
      if (send(d.out, queue.front().bytes.data(), queue.front().bytes.size(), 0) < 0) {
        ++d.send_failures;
      } else {
        ++d.forwarded;
        const auto late = Clock::now() - queue.front().due;
        d.late_sum += late;
        d.late_max = std::max(d.late_max, std::chrono::duration_cast<std::chrono::nanoseconds>(late));
      }
      queue.pop_front();
    }
    // Wait for a frame, or the next one's due time, or 10 ms (to see a stop request).
    const auto wait = queue.empty() ? std::chrono::nanoseconds(std::chrono::milliseconds(10))
                                    : std::max(std::chrono::nanoseconds(0), queue.front().due - Clock::now());
    const timespec timeout{static_cast<time_t>(wait.count() / 1000000000), static_cast<long>(wait.count() % 1000000000)};
    pollfd p{d.in, POLLIN, 0};
    if (ppoll(&p, 1, &timeout, nullptr) <= 0) continue;
    const ssize_t n = recv(d.in, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n > 0) queue.push_back({Clock::now() + delay, std::vector<unsigned char>(buffer.begin(), buffer.begin() + n)});
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"A link delay in user space (netem's delay, for a kernel without sch_netem): every Ethernet frame "
               "that arrives on A leaves by B after the delay, and B's by A. Runs until SIGINT or SIGTERM, then "
               "prints the frames it forwarded."};
  std::string a, b;
  long delay_us = 0;
  app.add_option("A", a, "one interface")->required();
  app.add_option("B", b, "the other interface")->required();
  app.add_option("--delay-us", delay_us, "one-way delay [us]")->required()->check(trep::integer_in(0, 1000000));
  int fifo_priority = 0;
  app.add_option("--fifo-priority", fifo_priority,
                 "SCHED_FIFO priority of both directions, with memory locked (0: normal scheduling); above a real-time "
                 "graph's, as the kernel's own delay would be")
      ->check(trep::integer_in(0, 99));
  if (const std::optional<int> exit = trep::parse_command_line(app, argc, argv, "trep_delay_link")) return *exit;
  if (a == b) {
    std::cerr << "trep_delay_link: A and B are the same interface\n";
    return 2;
  }
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  prctl(PR_SET_TIMERSLACK, 1UL);  // wake-ups at the due time, not 50 us after it
  if (fifo_priority > 0) {
    const sched_param priority{fifo_priority};
    if (sched_setscheduler(0, SCHED_FIFO, &priority) != 0 || mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      std::cerr << "trep_delay_link: --fifo-priority " << fifo_priority << ": " << std::strerror(errno) << "\n";
      return 2;
    }
  }
  Direction a_to_b, b_to_a;
  try {
    a_to_b.in = b_to_a.out = open_interface(a);
    a_to_b.out = b_to_a.in = open_interface(b);
  } catch (const std::exception& e) {
    std::cerr << "trep_delay_link: " << e.what() << "\n";
    return 2;
  }
  const std::chrono::microseconds delay(delay_us);
  std::thread backward([&] { forward(b_to_a, delay); });  // inherits the scheduling
  std::cerr << "trep_delay_link: " << a << " <-> " << b << ", " << delay_us << " us each way\n";
  forward(a_to_b, delay);
  backward.join();
  const std::uint64_t forwarded = a_to_b.forwarded + b_to_a.forwarded;
  const double late_mean_us =
      forwarded == 0 ? 0.0 : std::chrono::duration<double, std::micro>(a_to_b.late_sum + b_to_a.late_sum).count() / forwarded;
  const double late_max_us = std::chrono::duration<double, std::micro>(std::max(a_to_b.late_max, b_to_a.late_max)).count();
  std::cerr << "trep_delay_link: forwarded " << a_to_b.forwarded << " frames " << a << " -> " << b << ", "
            << b_to_a.forwarded << " " << b << " -> " << a << "; " << a_to_b.send_failures + b_to_a.send_failures
            << " could not be sent; sent after their due time by " << late_mean_us << " us on average, " << late_max_us
            << " us at most\n";
  close(a_to_b.in);
  close(a_to_b.out);
  return 0;
}
