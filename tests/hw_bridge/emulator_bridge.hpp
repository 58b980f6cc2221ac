#pragma once
// This test acting as the bridge: a UDP endpoint on an ephemeral port, trep_robot_emulator started
// to send to it (ChildProcess, files in a TempDir), and readers of its log and summary.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "../support/programs.hpp"
#include "trep/hw_bridge/conversions.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/protocol.hpp"
#include "trep/hw_bridge/udp_link.hpp"

namespace trep::hw_bridge::emulator_test {

using trep::model::Vec3;
namespace ts = trep::test_support;
using std::chrono::milliseconds;

inline const trep::model::TrepModel& model() {
  static const trep::model::TrepModel m = trep::model::load_model(TREP_MODEL_FILE);
  return m;
}

inline const DeviceConfig& device() {
  static const DeviceConfig d = load_device_config(ts::source("hw_bridge/device.yaml"), model().params.limits);
  return d;
}

// The emulator's CSV log, by column name.
struct Log {
  std::map<std::string, std::size_t> column;
  std::vector<std::vector<double>> rows;
  double at(std::size_t row, const std::string& name) const { return rows.at(row).at(column.at(name)); }
  Vec3 vec(std::size_t row, const std::string& prefix) const {
    return {at(row, prefix + "0"), at(row, prefix + "1"), at(row, prefix + "2")};
  }
};

inline Log parse_log(const std::string& text) {
  Log log;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  std::istringstream header(line);
  std::size_t i = 0;
  for (std::string name; std::getline(header, name, ',');) log.column[name] = i++;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::istringstream cells(line);
    for (std::string cell; std::getline(cells, cell, ',');) row.push_back(std::stod(cell));
    log.rows.push_back(row);
  }
  return log;
}

// This thread at SCHED_FIFO 80 while it lives (the emulator runs at 81), as a real bridge's loop:
// at normal priority a loaded machine (CI, two tests at once) delayed the test's answers past the
// robot's watchdog. Without the privilege it stays as it was.
class ScopedFifo {
 public:
  ScopedFifo() {
    saved_ok_ = pthread_getschedparam(pthread_self(), &policy_, &param_) == 0;
    const sched_param fifo{80};
    if (saved_ok_) pthread_setschedparam(pthread_self(), SCHED_FIFO, &fifo);
  }
  ~ScopedFifo() {
    if (saved_ok_) pthread_setschedparam(pthread_self(), policy_, &param_);
  }
  ScopedFifo(const ScopedFifo&) = delete;
  ScopedFifo& operator=(const ScopedFifo&) = delete;

 private:
  bool saved_ok_ = false;
  int policy_ = SCHED_OTHER;
  sched_param param_{};
};

// This test as the bridge: a UDP endpoint on an ephemeral port and the emulator sending to it.
class TestBridge {
 public:
  explicit TestBridge(const std::vector<std::string>& flags)
      : link_(Endpoint{0x7F000001, 0}),
        child_("trep_robot_emulator", argv(flags), {}, dir_.file("out"), dir_.file("err")) {}

  // The next datagram from the emulator, decoded (nullopt on timeout or once it has exited).
  std::optional<SensorPacket> receive(milliseconds timeout = milliseconds(3000)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      std::array<std::uint8_t, kMaxDatagramSize> buf{};
      Datagram dg;
      if (link_.receive(buf.data(), buf.size(), dg, milliseconds(20)) == ReceiveStatus::packet) {
        from_ = dg;
        SensorPacket p;
        const PacketStatus s = sensors_.receive(buf.data(), dg.length, p);
        if (s == PacketStatus::replayed) continue;  // a paced robot's resend of a packet not answered yet
        EXPECT_EQ(s, PacketStatus::ok) << to_string(s);
        robot_ = dg.from;
        if (s == PacketStatus::ok) return p;
      } else if (!child_.running()) {
        return std::nullopt;
      }
    }
    return std::nullopt;
  }

  CommandPacket make(const SensorPacket& s, const Vec3& rate, std::uint8_t enable) {
    CommandPacket c;
    c.seq = next_seq_++;
    c.answers_seq = s.seq;
    c.answers_robot_time_ns = s.robot_time_ns;
    c.joint_rate_rad_s = {rate[0], rate[1], rate[2]};
    c.enable_bits = enable;
    return c;
  }
  void send(const CommandPacket& c) {
    CommandBytes b;
    encode(c, b);
    send_bytes(b.data(), b.size());
  }
  void send_bytes(const std::uint8_t* data, std::size_t len) { ASSERT_TRUE(link_.reply(from_, data, len)); }
  void answer(const SensorPacket& s, const Vec3& rate, std::uint8_t enable) { send(make(s, rate, enable)); }

  // Answers every sensor packet with `respond` (nullopt: stay silent) until the emulator exits.
  void serve(const std::function<std::optional<CommandPacket>(const SensorPacket&)>& respond) {
    const ScopedFifo realtime;
    while (auto s = receive()) {
      received_.push_back(*s);
      if (auto c = respond(*s)) send(*c);
    }
  }

  int finish(milliseconds timeout = milliseconds(60000)) {
    const auto status = child_.wait_for(timeout);
    if (!status) {
      ADD_FAILURE() << "emulator did not exit; stderr: " << err();
      return child_.stop();
    }
    return *status;
  }

  std::map<std::string, double> summary() const {
    std::map<std::string, double> values;
    const std::string out = ts::read_file(dir_.file("out"));
    const auto at = out.find("summary ");
    if (at == std::string::npos) return values;
    std::istringstream words(out.substr(at + 8, out.find('\n', at) - at - 8));
    for (std::string w; words >> w;) {
      const auto eq = w.find('=');
      if (eq != std::string::npos && w.find_first_not_of("0123456789.", eq + 1) == std::string::npos)
        values[w.substr(0, eq)] = std::stod(w.substr(eq + 1));
    }
    return values;
  }
  Log log() const { return parse_log(ts::read_file(dir_.file("log.csv"))); }
  std::string log_text() const { return ts::read_file(dir_.file("log.csv")); }
  std::string err() const { return ts::read_file(dir_.file("err")); }
  std::string out() const { return ts::read_file(dir_.file("out")); }
  const std::vector<SensorPacket>& received() const { return received_; }
  trep::ChildProcess& process() { return child_; }
  const Endpoint& robot() const { return robot_; }
  const Receiver<SensorPacket>& sensors() const { return sensors_; }
  std::uint64_t take_seq() { return next_seq_++; }
  void set_next_seq(std::uint64_t s) { next_seq_ = s; }
  const ts::TempDir& dir() const { return dir_; }

 private:
  std::vector<std::string> argv(const std::vector<std::string>& flags) const {
    std::vector<std::string> a = {ts::binary("hw_bridge/trep_robot_emulator"), "--bridge", link_.local().to_string(),
                                  "--port", "0", "--log", dir_.file("log.csv")};
    a.insert(a.end(), flags.begin(), flags.end());
    return a;
  }

  ts::TempDir dir_;
  UdpLink link_;
  trep::ChildProcess child_;
  Endpoint robot_;
  Datagram from_;  // the last sensor datagram: answers go back to its sender
  Receiver<SensorPacket> sensors_;
  std::vector<SensorPacket> received_;
  std::uint64_t next_seq_ = 1;
};

// Answers with enable 0 until the robot first reports ARMED (PROTOCOL.md: the start-up re-arm),
// then `after` decides.
inline std::function<std::optional<CommandPacket>(const SensorPacket&)> arming(
    TestBridge& b, const std::function<std::optional<CommandPacket>(const SensorPacket&)>& after) {
  auto armed_once = std::make_shared<bool>(false);
  return [&b, after, armed_once](const SensorPacket& s) -> std::optional<CommandPacket> {
    *armed_once = *armed_once || (s.amplifier_status & amp_status::kArmed) != 0;
    if (!*armed_once) return b.make(s, Vec3::Zero(), 0);
    return after(s);
  };
}

inline Vec3 rate_for(std::uint64_t seq) { return Vec3(1e-3, -5e-4, 2e-4) * static_cast<double>(seq % 97); }

}  // namespace trep::hw_bridge::emulator_test
