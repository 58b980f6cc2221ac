#pragma once
// trep_robot_emulator's logic: TREP-R's I/O computer as PROTOCOL.md describes it, over the
// Simbody plant with its joint rate servo. Each piece is testable alone: the drive supervisor
// (enable, e-stop, watchdog), the delay line, the step-time histogram, the applied-command log;
// RobotEmulator ties them to the plant and a UdpLink. Not a DDS participant.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "trep/components/duration_histogram.hpp"
#include "trep/hw_bridge/device_config.hpp"
#include "trep/hw_bridge/protocol.hpp"
#include "trep/hw_bridge/udp_link.hpp"
#include "trep/model/model.hpp"

namespace trep::config {
class Node;
}

namespace trep::hw_bridge {

using trep::DurationHistogram;

// hw_bridge/emulator.yaml: what only the emulated robot knows (noise, true offsets, transport).
struct EmulatorConfig {
  std::uint64_t seed = 1;                 // noise and loss (separate streams)
  double robot_clock_start_s = 1000.0;    // the robot's clock at the first sensor packet
  double paced_timeout_s = 0.1;           // paced mode: a period without an answer within this is missed
  double gauge_noise_counts = 2.0;        // white noise sigma on the strain gauge
  double gauge_offset_counts = 0.0;       // the gauge's true constant offset (the bridge tares it)
  double accel_noise_m_s2 = 0.01;         // white noise sigma on the accelerometer
  double delay_s = 0.0;                   // one-way transport delay, each direction
  double loss_probability = 0.0;          // per packet, each direction
  std::uint32_t log_flush_lines = 500;    // the applied log is written out every this many periods
};
EmulatorConfig load_emulator_config(const std::string& path);
EmulatorConfig parse_emulator_config(const config::Node& root);

// The robot's amplifiers, e-stop and watchdog (PROTOCOL.md "Robot behaviour"). The robot starts
// stopped; a stop (start-up, watchdog trip, e-stop) latches until the e-stop input is released
// and a valid command with enable_bits 0 answers a sensor packet that already reported the stop.
// Real-time safe.
class DriveSupervisor {
 public:
  struct Output {
    model::Vec3 dq_ref_rad_s = model::Vec3::Zero();  // to the rate servo; 0 for disabled joints (brake)
    std::uint8_t enabled = 0;                        // amplifiers following their rate
    std::uint64_t command_seq = 0;                   // the command applied, 0: none
    std::uint64_t answers_seq = 0;
  };

  explicit DriveSupervisor(const DeviceConfig& device);

  // Every command that passed PROTOCOL.md's checks, in arrival order; the newest is held.
  void command(const CommandPacket& command) noexcept;
  // Start of the period whose sensor packet has `sensor_seq`: counts the watchdog, latches stops.
  void begin_period(bool estop_pressed, std::uint64_t sensor_seq) noexcept;
  // What the drives do over this period, at joint angles q.
  Output output(const model::Vec3& q_rad) noexcept;

  // amp_status bits for this period's sensor packet (without kTorqueLimited, the plant's).
  std::uint16_t status() const;
  bool armed() const { return armed_; }
  bool watchdog_tripped() const { return watchdog_latched_; }
  bool estop_latched() const { return estop_latched_; }
  std::uint64_t watchdog_trips() const { return watchdog_trips_; }
  std::uint64_t last_command_seq() const { return held_.seq; }

 private:
  void stop(std::uint64_t sensor_seq) noexcept;

  const DeviceConfig& device_;
  bool armed_ = false, watchdog_latched_ = false, estop_latched_ = false, estop_input_ = false;
  bool fresh_ = false;                 // a command arrived since the last begin_period
  std::uint32_t missed_periods_ = 0;
  std::uint64_t stop_reported_seq_ = 0;  // first sensor packet that reported the current stop
  std::uint64_t watchdog_trips_ = 0;
  CommandPacket held_;                 // seq 0: none since the last stop
  std::uint16_t output_bits_ = 0;      // enabled, rate-clamped and joint-limit bits of the last output
};

// A FIFO of datagrams held back by a constant transport delay. Fixed capacity; real-time safe.
class DelayLine {
 public:
  static constexpr std::size_t kCapacity = 256;
  struct Entry {
    std::int64_t release_ns = 0;
    std::size_t length = 0;
    Endpoint from;
    std::array<std::uint8_t, kMaxDatagramSize> bytes{};
  };
  // False when full (the datagram is dropped). Copies at most kMaxDatagramSize bytes; `length`
  // keeps the datagram's full length so an oversized one is still rejected by length.
  bool push(std::int64_t release_ns, const std::uint8_t* data, std::size_t length, const Endpoint& from) noexcept;
  const Entry* due(std::int64_t now_ns) const noexcept;  // the oldest if released by now
  void pop() noexcept;
  std::optional<std::int64_t> next_release_ns() const noexcept;
  std::size_t size() const { return count_; }

 private:
  std::array<Entry, kCapacity> ring_{};
  std::size_t head_ = 0, count_ = 0;
};


// One CSV line per period (header in PROTOCOL.md "Emulator log"), buffered and written out every
// `flush_lines` periods and at close, so the loop never waits on the disk for long.
class AppliedLog {
 public:
  struct Line {
    std::uint64_t seq = 0, robot_time_ns = 0, command_seq = 0, answers_seq = 0;
    std::uint8_t enable_bits = 0;
    bool estop = false, watchdog_tripped = false, armed = false;
    std::uint16_t status = 0;
    model::Vec3 dq_ref = model::Vec3::Zero(), q = model::Vec3::Zero(), dq = model::Vec3::Zero();
    double base_x_m = 0;
    model::Vec3 tau_nm = model::Vec3::Zero();
  };
  static const char* header();

  // Empty path: no log. Throws std::runtime_error naming the file.
  AppliedLog(const std::string& path, std::uint32_t flush_lines);
  ~AppliedLog();  // writes what is left
  AppliedLog(const AppliedLog&) = delete;
  AppliedLog& operator=(const AppliedLog&) = delete;
  void add(const Line& line) noexcept;
  void flush() noexcept;
  bool failed() const { return failed_; }

 private:
  static constexpr std::size_t kBufferBytes = 1 << 18;
  int fd_ = -1;
  std::uint32_t flush_lines_, pending_lines_ = 0;
  std::vector<char> buffer_;
  std::size_t used_ = 0;
  bool failed_ = false;
};

// The e-stop input: SIGUSR1 presses it, SIGUSR2 releases it (like a latching push button).
// install() sets the handlers; a press shorter than a period is still seen (presses() counts).
struct EstopInput {
  static void install();
  static bool pressed();
  static std::uint64_t presses();
  static void press();    // for --estop-at and tests
  static void release();
};

struct EmulatorOptions {
  bool paced = false;
  double duration_s = 0;                  // robot time; 0: until stopped
  Endpoint bridge;                        // where sensor packets go (commands accepted from here only)
  Endpoint local;                         // the robot's own address (port 0: ephemeral)
  std::string log_path;                   // CSV of what was applied; empty: none
  std::optional<model::Vec3> initial_q_rad;  // default: the model's initial state
  std::optional<double> estop_at_s;       // press the e-stop at this robot time since the start
};

// Counters for the exit summary and the tests.
struct EmulatorStats {
  std::uint64_t periods = 0, sensor_sent = 0, sensor_lost = 0, send_errors = 0;
  std::uint64_t command_received = 0, command_lost = 0;  // datagrams read; of them lost by the emulation
  std::uint64_t delay_overflow = 0, paced_timeouts = 0, paced_resends = 0, watchdog_trips = 0, estop_presses = 0,
                late_ticks = 0;
  PacketCounters commands;
};

class RobotEmulator {
 public:
  // Binds the UDP endpoint, sets the plant to its initial state. Throws on bad options.
  RobotEmulator(const model::TrepModel& model, const DeviceConfig& device, const EmulatorConfig& config,
                const EmulatorOptions& options);
  ~RobotEmulator();
  const Endpoint& local() const;
  // Runs until the duration is over or Shutdown is requested; flushes the log.
  void run();
  const EmulatorStats& stats() const;
  // One line: "periods=... sensor_sent=... commands: accepted=... rejected=... bad_crc=...
  // step_us_median=..." (key=value, for people and tests).
  std::string summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::hw_bridge
