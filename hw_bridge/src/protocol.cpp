#include "trep/hw_bridge/protocol.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace trep::hw_bridge {
namespace {

// Offsets of PROTOCOL.md's tables.
namespace sensor_at {
constexpr std::size_t kMagic = 0, kVersion = 4, kFlags = 6, kSeq = 8, kTime = 16, kEncoders = 24, kGauge = 36,
                      kAccel = 40, kStatus = 44, kEstop = 46, kReserved = 47, kLastCommand = 48,
                      kRejected = 56, kCrc = 60;
}  // namespace sensor_at
namespace command_at {
constexpr std::size_t kMagic = 0, kVersion = 4, kFlags = 6, kSeq = 8, kAnswers = 16, kAnswersTime = 24,
                      kRates = 32, kEnable = 56, kReserved = 57, kCrc = 60;
}  // namespace command_at

void put_u8(std::uint8_t* p, std::uint8_t v) { p[0] = v; }
void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_i32(std::uint8_t* p, std::int32_t v) { put_u32(p, static_cast<std::uint32_t>(v)); }
void put_f64(std::uint8_t* p, double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);  // the binary64 pattern; byte order is set by put_u64
  put_u64(p, bits);
}

std::uint16_t get_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::int32_t get_i32(const std::uint8_t* p) { return static_cast<std::int32_t>(get_u32(p)); }
double get_f64(const std::uint8_t* p) {
  const std::uint64_t bits = get_u64(p);
  double v = 0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

template <std::size_t N>
void put_header(std::array<std::uint8_t, N>& out, const std::array<std::uint8_t, 4>& magic, std::uint16_t flags) {
  for (std::size_t i = 0; i < 4; ++i) out[i] = magic[i];
  put_u16(&out[4], kProtocolVersion);
  put_u16(&out[6], flags);
}

template <std::size_t N>
void put_crc(std::array<std::uint8_t, N>& out) {
  put_u32(&out[N - 4], crc32_ieee(out.data(), N - 4));
}

// The checks every packet shares, in PROTOCOL.md's order up to the CRC.
PacketStatus check_frame(const std::uint8_t* data, std::size_t len, std::size_t size,
                         const std::array<std::uint8_t, 4>& magic) {
  if (data == nullptr || len != size) return PacketStatus::wrong_length;
  if (std::memcmp(data, magic.data(), magic.size()) != 0) return PacketStatus::bad_magic;
  if (get_u16(data + 4) != kProtocolVersion) return PacketStatus::wrong_version;
  if (get_u32(data + size - 4) != crc32_ieee(data, size - 4)) return PacketStatus::bad_crc;
  return PacketStatus::ok;
}

constexpr const char* kStatusNames[kPacketStatusCount] = {
    "ok",        "wrong_source", "wrong_length", "bad_magic", "wrong_version",  "bad_crc",    "non_finite",
    "bad_field", "replayed",     "out_of_order", "stale",     "unknown_answer", "late_answer"};

}  // namespace

const char* to_string(PacketStatus status) {
  const auto i = static_cast<std::size_t>(status);
  return i < kPacketStatusCount ? kStatusNames[i] : "invalid_status";
}

std::uint32_t crc32_ieee(const std::uint8_t* data, std::size_t len) noexcept {
  return static_cast<std::uint32_t>(crc32(crc32(0L, Z_NULL, 0), data, static_cast<uInt>(len)));
}

void encode(const SensorPacket& p, SensorBytes& out) noexcept {
  using namespace sensor_at;
  put_header(out, kSensorMagic, p.flags);
  put_u64(&out[kSeq], p.seq);
  put_u64(&out[kTime], p.robot_time_ns);
  for (int j = 0; j < kJoints; ++j) put_i32(&out[kEncoders + 4 * j], p.encoder_counts[j]);
  put_i32(&out[kGauge], p.gauge_counts);
  put_i32(&out[kAccel], p.accel_counts);
  put_u16(&out[kStatus], p.amplifier_status);
  put_u8(&out[kEstop], p.estop_pressed ? 1 : 0);
  put_u8(&out[kReserved], 0);
  put_u64(&out[kLastCommand], p.last_command_seq);
  put_u32(&out[kRejected], p.rejected_commands);
  put_crc(out);
}

void encode(const CommandPacket& p, CommandBytes& out) noexcept {
  using namespace command_at;
  put_header(out, kCommandMagic, 0);
  put_u64(&out[kSeq], p.seq);
  put_u64(&out[kAnswers], p.answers_seq);
  put_u64(&out[kAnswersTime], p.answers_robot_time_ns);
  for (int j = 0; j < kJoints; ++j) put_f64(&out[kRates + 8 * j], p.joint_rate_rad_s[j]);
  put_u8(&out[kEnable], p.enable_bits);
  for (std::size_t i = kReserved; i < kCrc; ++i) out[i] = 0;
  put_crc(out);
}

PacketStatus decode(const std::uint8_t* d, std::size_t len, SensorPacket& p) noexcept {
  using namespace sensor_at;
  const PacketStatus frame = check_frame(d, len, kSensorPacketSize, kSensorMagic);
  if (frame != PacketStatus::ok) return frame;
  p.flags = get_u16(d + kFlags);
  p.seq = get_u64(d + kSeq);
  p.robot_time_ns = get_u64(d + kTime);
  for (int j = 0; j < kJoints; ++j) p.encoder_counts[j] = get_i32(d + kEncoders + 4 * j);
  p.gauge_counts = get_i32(d + kGauge);
  p.accel_counts = get_i32(d + kAccel);
  p.amplifier_status = get_u16(d + kStatus);
  const std::uint8_t estop = d[kEstop];
  p.estop_pressed = estop == 1;
  p.last_command_seq = get_u64(d + kLastCommand);
  p.rejected_commands = get_u32(d + kRejected);
  const bool fields_ok = p.seq != 0 && (p.flags & ~sensor_flag::kKnown) == 0 &&
                         (p.amplifier_status & ~amp_status::kKnown) == 0 && estop <= 1 && d[kReserved] == 0 &&
                         (p.has_accelerometer() || p.accel_counts == 0);
  return fields_ok ? PacketStatus::ok : PacketStatus::bad_field;
}

PacketStatus decode(const std::uint8_t* d, std::size_t len, CommandPacket& p) noexcept {
  using namespace command_at;
  const PacketStatus frame = check_frame(d, len, kCommandPacketSize, kCommandMagic);
  if (frame != PacketStatus::ok) return frame;
  p.seq = get_u64(d + kSeq);
  p.answers_seq = get_u64(d + kAnswers);
  p.answers_robot_time_ns = get_u64(d + kAnswersTime);
  for (int j = 0; j < kJoints; ++j) {
    p.joint_rate_rad_s[j] = get_f64(d + kRates + 8 * j);
    if (!std::isfinite(p.joint_rate_rad_s[j])) return PacketStatus::non_finite;
  }
  p.enable_bits = d[kEnable];
  bool reserved_zero = get_u16(d + kFlags) == 0;
  for (std::size_t i = kReserved; i < kCrc; ++i) reserved_zero = reserved_zero && d[i] == 0;
  const bool fields_ok = p.seq != 0 && p.answers_seq != 0 && (p.enable_bits & ~kEnableAll) == 0 && reserved_zero;
  return fields_ok ? PacketStatus::ok : PacketStatus::bad_field;
}

std::uint64_t PacketCounters::rejected() const {
  std::uint64_t n = 0;
  for (std::size_t i = 1; i < kPacketStatusCount; ++i) n += by_status[i];
  return n;
}

std::string PacketCounters::to_string() const {
  std::string s = "accepted=" + std::to_string(accepted()) + " rejected=" + std::to_string(rejected());
  for (std::size_t i = 1; i < kPacketStatusCount; ++i)
    if (by_status[i] != 0) s += std::string(" ") + kStatusNames[i] + "=" + std::to_string(by_status[i]);
  return s;
}

PacketStatus SequenceGuard::check(std::uint64_t seq) noexcept {
  if (seq > newest_) {
    const std::uint64_t ahead = seq - newest_;
    if (newest_ != 0) {
      skipped_ += ahead - 1;
      // Shift the window so bit 0 stands for seq - 1, and mark the previous newest as seen.
      seen_ = ahead >= kWindow ? 0 : seen_ << ahead;
      if (ahead <= kWindow) seen_ |= std::uint64_t{1} << (ahead - 1);
    }
    newest_ = seq;
    return PacketStatus::ok;
  }
  if (seq == newest_) return PacketStatus::replayed;
  const std::uint64_t behind = newest_ - seq;
  if (behind > kWindow) return PacketStatus::stale;
  const std::uint64_t bit = std::uint64_t{1} << (behind - 1);
  if ((seen_ & bit) != 0) return PacketStatus::replayed;
  seen_ |= bit;
  return PacketStatus::out_of_order;
}

AnswerCheck::AnswerCheck(std::uint32_t max_age_periods)
    : max_age_periods_(std::min(std::max<std::uint32_t>(max_age_periods, 1), kMaxAnswerAgePeriods)) {}

void AnswerCheck::sent(std::uint64_t seq, std::uint64_t robot_time_ns) noexcept {
  recent_[seq % kMaxAnswerAgePeriods] = {seq, robot_time_ns};
  newest_ = seq;
}

PacketStatus AnswerCheck::check(const CommandPacket& c) const noexcept {
  if (newest_ == 0 || c.answers_seq > newest_) return PacketStatus::unknown_answer;
  if (newest_ - c.answers_seq >= max_age_periods_) return PacketStatus::late_answer;
  const Sent& s = recent_[c.answers_seq % kMaxAnswerAgePeriods];
  if (s.seq != c.answers_seq || s.robot_time_ns != c.answers_robot_time_ns) return PacketStatus::unknown_answer;
  return PacketStatus::ok;
}

}  // namespace trep::hw_bridge
