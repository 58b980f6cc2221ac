#pragma once
// The TREP-R device protocol (hw_bridge/PROTOCOL.md): fixed-size little-endian UDP packets between
// the robot's I/O computer (sends a SensorPacket every period) and the bridge (answers each with a
// CommandPacket). Encoding and decoding write and read every field byte by byte (no struct memcpy),
// never allocate and never throw: they are meant for the 1 kHz loop.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace trep::hw_bridge {

inline constexpr std::uint16_t kProtocolVersion = 1;
inline constexpr std::array<std::uint8_t, 4> kSensorMagic = {'T', 'R', 'P', 'S'};
inline constexpr std::array<std::uint8_t, 4> kCommandMagic = {'T', 'R', 'P', 'C'};
inline constexpr std::size_t kSensorPacketSize = 64;
inline constexpr std::size_t kCommandPacketSize = 64;
// Larger than any valid packet, so a receiver sees (and rejects) oversized datagrams by length.
inline constexpr std::size_t kMaxDatagramSize = 128;
inline constexpr int kJoints = 3;

// SensorPacket::flags.
namespace sensor_flag {
inline constexpr std::uint16_t kPaced = 1u << 0;             // the robot steps only on commands
inline constexpr std::uint16_t kAccelerometer = 1u << 1;     // accel_counts holds a sample
inline constexpr std::uint16_t kKnown = kPaced | kAccelerometer;
}  // namespace sensor_flag

// SensorPacket::amplifier_status.
namespace amp_status {
inline constexpr std::uint16_t enabled(int joint) { return static_cast<std::uint16_t>(1u << joint); }
inline constexpr std::uint16_t kEnabledMask = 0x0007;       // bits 0..2: amplifier i follows its rate
inline constexpr std::uint16_t kArmed = 1u << 3;             // the robot follows commands (not stopped)
inline constexpr std::uint16_t kWatchdogTripped = 1u << 4;   // stopped by its watchdog (latched)
inline constexpr std::uint16_t kEstopLatched = 1u << 5;      // stopped by the e-stop (latched)
inline constexpr std::uint16_t kRateClamped = 1u << 6;       // a commanded rate exceeded the robot's limit
inline constexpr std::uint16_t kJointLimit = 1u << 7;        // a joint is at a limit: motion beyond it blocked
inline constexpr std::uint16_t kTorqueLimited = 1u << 8;     // the rate servo saturated last period
inline constexpr std::uint16_t kKnown = 0x01FF;
}  // namespace amp_status

// CommandPacket::enable_bits: bit i enables joint i's amplifier.
inline constexpr std::uint8_t kEnableAll = 0x07;

struct SensorPacket {
  std::uint16_t flags = 0;                         // sensor_flag bits
  std::uint64_t seq = 0;                           // 1, 2, ...: one per period, strictly increasing
  std::uint64_t robot_time_ns = 0;                 // robot clock at the sample instant (not from 0)
  std::array<std::int32_t, kJoints> encoder_counts{};
  std::int32_t gauge_counts = 0;                   // base strain gauge, raw ADC counts
  std::int32_t accel_counts = 0;                   // base accelerometer, raw; 0 without kAccelerometer
  std::uint16_t amplifier_status = 0;              // amp_status bits
  bool estop_pressed = false;                      // the e-stop input (latches until released)
  std::uint64_t last_command_seq = 0;              // newest command the robot accepted, 0: none yet
  std::uint32_t rejected_commands = 0;             // command packets the robot rejected so far (wraps)

  bool paced() const { return (flags & sensor_flag::kPaced) != 0; }
  bool has_accelerometer() const { return (flags & sensor_flag::kAccelerometer) != 0; }
};

struct CommandPacket {
  std::uint64_t seq = 0;                           // the bridge's own: 1, 2, ..., strictly increasing
  std::uint64_t answers_seq = 0;                   // SensorPacket::seq this command answers
  std::uint64_t answers_robot_time_ns = 0;         // that sensor packet's robot_time_ns, echoed
  std::array<double, kJoints> joint_rate_rad_s{};  // IEEE-754 binary64 on the wire
  std::uint8_t enable_bits = 0;                    // bit i: joint i enabled; others must be 0
};

// Why a packet was rejected; also indexes PacketCounters. Order = PROTOCOL.md's validation order.
enum class PacketStatus : std::uint8_t {
  ok,
  wrong_source,    // not from the configured peer
  wrong_length,
  bad_magic,
  wrong_version,
  bad_crc,
  non_finite,      // a rate field is NaN or infinite
  bad_field,       // seq 0, reserved bits or bytes set, e-stop byte not 0/1, ...
  replayed,        // a sequence number seen before
  out_of_order,    // older than the newest accepted, not seen before
  stale,           // older than the guard's window (cannot tell replayed from late)
  unknown_answer,  // answers a sensor packet the robot did not send (or with another timestamp)
  late_answer,     // answers a sensor packet older than the allowed age
};
inline constexpr std::size_t kPacketStatusCount = 13;
const char* to_string(PacketStatus status);

using SensorBytes = std::array<std::uint8_t, kSensorPacketSize>;
using CommandBytes = std::array<std::uint8_t, kCommandPacketSize>;

// CRC-32 of PROTOCOL.md (zlib's crc32: IEEE 802.3, reflected 0xEDB88320, init and xorout 0xFFFFFFFF).
std::uint32_t crc32_ieee(const std::uint8_t* data, std::size_t len) noexcept;

// Encodes every field (magic, version and CRC included). Real-time safe.
void encode(const SensorPacket& packet, SensorBytes& out) noexcept;
void encode(const CommandPacket& packet, CommandBytes& out) noexcept;

// Checks length, magic, version, CRC, finite values and field ranges, in that order, then fills
// `out`; `out` is unspecified unless ok. Real-time safe. The sequence rules are SequenceGuard's.
PacketStatus decode(const std::uint8_t* data, std::size_t len, SensorPacket& out) noexcept;
PacketStatus decode(const std::uint8_t* data, std::size_t len, CommandPacket& out) noexcept;

// Per-class counts of received packets. Plain data: copy it out of the loop for reports.
struct PacketCounters {
  std::array<std::uint64_t, kPacketStatusCount> by_status{};

  void count(PacketStatus status) noexcept { ++by_status[static_cast<std::size_t>(status)]; }
  std::uint64_t of(PacketStatus status) const { return by_status[static_cast<std::size_t>(status)]; }
  std::uint64_t accepted() const { return of(PacketStatus::ok); }
  std::uint64_t rejected() const;
  // "accepted=998 rejected=3 bad_crc=2 replayed=1": the non-zero classes only.
  std::string to_string() const;
};

// Accepts strictly increasing sequence numbers and classifies the rest. Remembers the last 64
// sequence numbers below the newest (like IPsec's anti-replay window) to tell a replay from a
// packet that was overtaken. Real-time safe.
class SequenceGuard {
 public:
  static constexpr std::uint64_t kWindow = 64;

  // ok (and remembered as the newest) or replayed / out_of_order / stale.
  PacketStatus check(std::uint64_t seq) noexcept;
  std::uint64_t newest() const { return newest_; }  // 0: none accepted yet
  // Sequence numbers skipped by accepted ones (lost, or overtaken and then rejected).
  std::uint64_t skipped() const { return skipped_; }
  void reset() noexcept { *this = SequenceGuard(); }

 private:
  std::uint64_t newest_ = 0;
  std::uint64_t seen_ = 0;  // bit i: newest_ - 1 - i has arrived
  std::uint64_t skipped_ = 0;
};

// The robot's answer rule: a command must answer one of its last `max_age_periods` sensor
// packets and echo that packet's timestamp. Real-time safe.
inline constexpr std::uint32_t kMaxAnswerAgePeriods = 16;
class AnswerCheck {
 public:
  explicit AnswerCheck(std::uint32_t max_age_periods = 1);  // clamped to [1, kMaxAnswerAgePeriods]
  // Call for every sensor packet the robot produces (lost ones too), seq increasing by one.
  void sent(std::uint64_t seq, std::uint64_t robot_time_ns) noexcept;
  // ok, late_answer (older than the allowed age) or unknown_answer (never sent, or another time).
  PacketStatus check(const CommandPacket& command) const noexcept;
  std::uint64_t newest() const { return newest_; }

 private:
  struct Sent {
    std::uint64_t seq = 0, robot_time_ns = 0;
  };
  std::array<Sent, kMaxAnswerAgePeriods> recent_{};
  std::uint64_t newest_ = 0;
  std::uint32_t max_age_periods_;
};

// Decode, then the sequence guard, then an optional extra rule (the robot's answer check), each
// outcome counted: one call per datagram. Real-time safe.
template <class Packet>
class Receiver {
 public:
  PacketStatus receive(const std::uint8_t* data, std::size_t len, Packet& out) noexcept {
    return receive(data, len, out, [](const Packet&) { return PacketStatus::ok; });
  }
  template <class ExtraCheck>
  PacketStatus receive(const std::uint8_t* data, std::size_t len, Packet& out, ExtraCheck&& extra) noexcept {
    PacketStatus status = decode(data, len, out);
    if (status == PacketStatus::ok) status = guard_.check(out.seq);
    if (status == PacketStatus::ok) status = extra(static_cast<const Packet&>(out));
    counters_.count(status);
    return status;
  }
  // A datagram refused before decoding (e.g. wrong_source).
  void reject(PacketStatus status) noexcept { counters_.count(status); }
  const PacketCounters& counters() const { return counters_; }
  const SequenceGuard& guard() const { return guard_; }
  void reset() noexcept { *this = Receiver(); }

 private:
  SequenceGuard guard_;
  PacketCounters counters_;
};

}  // namespace trep::hw_bridge
