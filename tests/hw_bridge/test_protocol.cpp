// The packet codec against PROTOCOL.md: round trips, the worked examples byte for byte, CRC range,
// and seeded fuzzing in which every bad packet is rejected with its class and counted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "../../bench/alloc_counter.hpp"
#include "trep/hw_bridge/protocol.hpp"

using namespace trep::hw_bridge;

namespace {

// The worked examples of PROTOCOL.md.
SensorPacket example_sensor() {
  SensorPacket p;
  p.flags = sensor_flag::kPaced | sensor_flag::kAccelerometer;
  p.seq = 42;
  p.robot_time_ns = 1000041000000ull;
  p.encoder_counts = {51851, -42535, 38013};
  p.gauge_counts = 1301;
  p.accel_counts = -52;
  p.amplifier_status = amp_status::kArmed | amp_status::kEnabledMask;
  p.estop_pressed = false;
  p.last_command_seq = 16;
  p.rejected_commands = 0;
  return p;
}

CommandPacket example_command() {
  CommandPacket c;
  c.seq = 17;
  c.answers_seq = 42;
  c.answers_robot_time_ns = 1000041000000ull;
  c.joint_rate_rad_s = {0.25, -0.5, 0.125};
  c.enable_bits = kEnableAll;
  return c;
}

// The hex block after "<!-- example: NAME -->" in PROTOCOL.md ("00: 54 52 ..." rows).
std::vector<std::uint8_t> protocol_example(const std::string& name) {
  std::ifstream in(std::string(TREP_SOURCE_DIR) + "/hw_bridge/PROTOCOL.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const auto marker = text.find("<!-- example: " + name + " -->");
  EXPECT_NE(marker, std::string::npos) << name;
  if (marker == std::string::npos) return {};
  const auto open = text.find("```", marker);
  const auto body = text.find('\n', open) + 1;
  const auto close = text.find("```", body);
  std::istringstream lines(text.substr(body, close - body));
  std::vector<std::uint8_t> bytes;
  for (std::string line; std::getline(lines, line);) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::istringstream hex(line.substr(colon + 1));
    for (std::string b; hex >> b;) bytes.push_back(static_cast<std::uint8_t>(std::stoul(b, nullptr, 16)));
  }
  return bytes;
}

template <std::size_t N>
void set_crc(std::array<std::uint8_t, N>& b) {
  const std::uint32_t crc = crc32_ieee(b.data(), N - 4);
  for (int i = 0; i < 4; ++i) b[N - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

void expect_same(const SensorPacket& a, const SensorPacket& b) {
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.robot_time_ns, b.robot_time_ns);
  EXPECT_EQ(a.encoder_counts, b.encoder_counts);
  EXPECT_EQ(a.gauge_counts, b.gauge_counts);
  EXPECT_EQ(a.accel_counts, b.accel_counts);
  EXPECT_EQ(a.amplifier_status, b.amplifier_status);
  EXPECT_EQ(a.estop_pressed, b.estop_pressed);
  EXPECT_EQ(a.last_command_seq, b.last_command_seq);
  EXPECT_EQ(a.rejected_commands, b.rejected_commands);
}

void expect_same(const CommandPacket& a, const CommandPacket& b) {
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.answers_seq, b.answers_seq);
  EXPECT_EQ(a.answers_robot_time_ns, b.answers_robot_time_ns);
  for (int j = 0; j < 3; ++j)  // bit patterns: -0.0 and denormals must survive
    EXPECT_EQ(std::memcmp(&a.joint_rate_rad_s[j], &b.joint_rate_rad_s[j], sizeof(double)), 0) << j;
  EXPECT_EQ(a.enable_bits, b.enable_bits);
}

}  // namespace

TEST(Crc, IsZlibsIeee8023) {
  const char* check = "123456789";  // the catalogue's check input for CRC-32/ISO-HDLC
  EXPECT_EQ(crc32_ieee(reinterpret_cast<const std::uint8_t*>(check), 9), 0xCBF43926u);
  EXPECT_EQ(crc32_ieee(nullptr, 0), 0u);
}

TEST(Crc, CoversBytesZeroToSixtyAndSitsAtSixty) {
  SensorBytes s;
  encode(example_sensor(), s);
  const std::uint32_t stored = s[60] | (s[61] << 8) | (s[62] << 16) | (std::uint32_t(s[63]) << 24);
  EXPECT_EQ(stored, crc32_ieee(s.data(), 60));
  CommandBytes c;
  encode(example_command(), c);
  const std::uint32_t stored_c = c[60] | (c[61] << 8) | (c[62] << 16) | (std::uint32_t(c[63]) << 24);
  EXPECT_EQ(stored_c, crc32_ieee(c.data(), 60));
}

TEST(Layout, SensorMatchesProtocolExample) {
  SensorBytes b;
  encode(example_sensor(), b);
  const std::vector<std::uint8_t> doc = protocol_example("sensor");
  ASSERT_EQ(doc.size(), kSensorPacketSize);
  for (std::size_t i = 0; i < kSensorPacketSize; ++i) EXPECT_EQ(b[i], doc[i]) << "byte " << i;
  SensorPacket back;
  ASSERT_EQ(decode(doc.data(), doc.size(), back), PacketStatus::ok);
  expect_same(back, example_sensor());
}

TEST(Layout, CommandMatchesProtocolExample) {
  CommandBytes b;
  encode(example_command(), b);
  const std::vector<std::uint8_t> doc = protocol_example("command");
  ASSERT_EQ(doc.size(), kCommandPacketSize);
  for (std::size_t i = 0; i < kCommandPacketSize; ++i) EXPECT_EQ(b[i], doc[i]) << "byte " << i;
  CommandPacket back;
  ASSERT_EQ(decode(doc.data(), doc.size(), back), PacketStatus::ok);
  expect_same(back, example_command());
}

TEST(Layout, FieldsAtTheirDocumentedOffsets) {
  SensorBytes s;
  encode(example_sensor(), s);
  EXPECT_EQ(std::string(s.begin(), s.begin() + 4), "TRPS");
  EXPECT_EQ(s[4], 1);     // version, little-endian
  EXPECT_EQ(s[8], 42);    // seq
  EXPECT_EQ(s[36], 1301 & 0xFF);  // gauge
  EXPECT_EQ(s[40], static_cast<std::uint8_t>(-52));  // accel, two's complement
  CommandBytes c;
  encode(example_command(), c);
  EXPECT_EQ(std::string(c.begin(), c.begin() + 4), "TRPC");
  EXPECT_EQ(c[16], 42);   // answers_seq
  EXPECT_EQ(c[39], 0x3F); // 0.25 = 0x3FD0000000000000, most significant byte last
  EXPECT_EQ(c[38], 0xD0);
  EXPECT_EQ(c[56], 0x07); // enable bits
}

TEST(RoundTrip, SensorExtremes) {
  SensorPacket p;
  p.flags = sensor_flag::kAccelerometer;
  p.seq = std::numeric_limits<std::uint64_t>::max();
  p.robot_time_ns = std::numeric_limits<std::uint64_t>::max() - 1;
  p.encoder_counts = {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(), -1};
  p.gauge_counts = std::numeric_limits<std::int32_t>::min();
  p.accel_counts = std::numeric_limits<std::int32_t>::max();
  p.amplifier_status = amp_status::kKnown;
  p.estop_pressed = true;
  p.last_command_seq = std::numeric_limits<std::uint64_t>::max();
  p.rejected_commands = std::numeric_limits<std::uint32_t>::max();
  SensorBytes b;
  encode(p, b);
  SensorPacket back;
  ASSERT_EQ(decode(b.data(), b.size(), back), PacketStatus::ok);
  expect_same(back, p);
  EXPECT_TRUE(back.has_accelerometer());
  EXPECT_FALSE(back.paced());
}

TEST(RoundTrip, CommandExtremes) {
  const double big = std::numeric_limits<double>::max(), tiny = std::numeric_limits<double>::denorm_min();
  for (const std::array<double, 3>& rates : {std::array<double, 3>{big, -big, tiny}, std::array<double, 3>{-0.0, 0.0, -tiny},
                                             std::array<double, 3>{1e-300, -6.0, 6.0}}) {
    CommandPacket c;
    c.seq = std::numeric_limits<std::uint64_t>::max();
    c.answers_seq = 1;
    c.answers_robot_time_ns = std::numeric_limits<std::uint64_t>::max();
    c.joint_rate_rad_s = rates;
    c.enable_bits = 0x05;
    CommandBytes b;
    encode(c, b);
    CommandPacket back;
    ASSERT_EQ(decode(b.data(), b.size(), back), PacketStatus::ok);
    expect_same(back, c);
  }
}

TEST(RoundTrip, SeededRandomFields) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 2000; ++i) {
    SensorPacket p;
    p.flags = static_cast<std::uint16_t>(rng() & sensor_flag::kKnown);
    p.seq = rng() | 1;
    p.robot_time_ns = rng();
    for (auto& e : p.encoder_counts) e = static_cast<std::int32_t>(rng());
    p.gauge_counts = static_cast<std::int32_t>(rng());
    p.accel_counts = p.has_accelerometer() ? static_cast<std::int32_t>(rng()) : 0;
    p.amplifier_status = static_cast<std::uint16_t>(rng() & amp_status::kKnown);
    p.estop_pressed = (rng() & 1) != 0;
    p.last_command_seq = rng();
    p.rejected_commands = static_cast<std::uint32_t>(rng());
    SensorBytes sb;
    encode(p, sb);
    SensorPacket ps;
    ASSERT_EQ(decode(sb.data(), sb.size(), ps), PacketStatus::ok);
    expect_same(ps, p);

    CommandPacket c;
    c.seq = rng() | 1;
    c.answers_seq = rng() | 1;
    c.answers_robot_time_ns = rng();
    for (auto& r : c.joint_rate_rad_s) {
      const std::uint64_t bits = rng() & ~(std::uint64_t{0x7FF} << 52);  // exponent below all-ones: finite
      std::memcpy(&r, &bits, sizeof r);
    }
    c.enable_bits = static_cast<std::uint8_t>(rng() & kEnableAll);
    CommandBytes cb;
    encode(c, cb);
    CommandPacket pc;
    ASSERT_EQ(decode(cb.data(), cb.size(), pc), PacketStatus::ok);
    expect_same(pc, c);
  }
}

TEST(Fuzz, SeededRandomBytesAreAllRejectedAndCounted) {
  std::mt19937_64 rng(1);
  Receiver<SensorPacket> sensors;
  Receiver<CommandPacket> commands;
  std::array<std::uint8_t, kMaxDatagramSize> buf{};
  constexpr int kStrings = 10000;
  for (int i = 0; i < kStrings; ++i) {
    const std::size_t len = rng() % (buf.size() + 1);
    for (std::size_t k = 0; k < len; ++k) buf[k] = static_cast<std::uint8_t>(rng());
    // Half of them get a valid header at the right length: they must die at the CRC.
    if (i % 2 == 1) {
      const bool sensor = i % 4 == 1;
      const auto& magic = sensor ? kSensorMagic : kCommandMagic;
      std::copy(magic.begin(), magic.end(), buf.begin());
      buf[4] = 1;
      buf[5] = 0;
      SensorPacket s;
      CommandPacket c;
      EXPECT_EQ(sensor ? decode(buf.data(), 64, s) : decode(buf.data(), 64, c), PacketStatus::bad_crc);
    }
    SensorPacket s;
    CommandPacket c;
    EXPECT_NE(sensors.receive(buf.data(), len, s), PacketStatus::ok);
    EXPECT_NE(commands.receive(buf.data(), len, c), PacketStatus::ok);
  }
  EXPECT_EQ(sensors.counters().accepted(), 0u);
  EXPECT_EQ(sensors.counters().rejected(), std::uint64_t(kStrings));
  EXPECT_EQ(commands.counters().accepted(), 0u);
  EXPECT_EQ(commands.counters().rejected(), std::uint64_t(kStrings));
  EXPECT_GT(sensors.counters().of(PacketStatus::wrong_length), 0u);
  EXPECT_GT(sensors.counters().of(PacketStatus::bad_crc), 0u);
}

TEST(Fuzz, EveryTruncationAndExtensionIsWrongLength) {
  SensorBytes s;
  encode(example_sensor(), s);
  CommandBytes c;
  encode(example_command(), c);
  std::array<std::uint8_t, kMaxDatagramSize> longer{};
  std::copy(s.begin(), s.end(), longer.begin());
  SensorPacket sp;
  CommandPacket cp;
  for (std::size_t len = 0; len <= kMaxDatagramSize; ++len) {
    if (len == kSensorPacketSize) continue;
    EXPECT_EQ(decode(longer.data(), len, sp), PacketStatus::wrong_length) << len;
  }
  std::copy(c.begin(), c.end(), longer.begin());
  for (std::size_t len = 0; len <= kMaxDatagramSize; ++len) {
    if (len == kCommandPacketSize) continue;
    EXPECT_EQ(decode(longer.data(), len, cp), PacketStatus::wrong_length) << len;
  }
  EXPECT_EQ(decode(nullptr, 64, sp), PacketStatus::wrong_length);
}

TEST(Fuzz, EverySingleBitFlipIsCaught) {
  SensorBytes s;
  encode(example_sensor(), s);
  CommandBytes c;
  encode(example_command(), c);
  for (std::size_t bit = 0; bit < 64 * 8; ++bit) {
    const std::size_t byte = bit / 8;
    const PacketStatus expected = byte < 4 ? PacketStatus::bad_magic
                                  : byte < 6 ? PacketStatus::wrong_version
                                             : PacketStatus::bad_crc;
    SensorBytes fs = s;
    fs[byte] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    SensorPacket sp;
    EXPECT_EQ(decode(fs.data(), fs.size(), sp), expected) << "sensor bit " << bit;
    CommandBytes fc = c;
    fc[byte] ^= static_cast<std::uint8_t>(1u << (bit % 8));
    CommandPacket cp;
    EXPECT_EQ(decode(fc.data(), fc.size(), cp), expected) << "command bit " << bit;
  }
}

TEST(Fuzz, WrongMagicAndWrongVersion) {
  SensorBytes s;
  encode(example_sensor(), s);
  CommandPacket cp;
  EXPECT_EQ(decode(s.data(), s.size(), cp), PacketStatus::bad_magic);  // a sensor packet is no command
  CommandBytes c;
  encode(example_command(), c);
  SensorPacket sp;
  EXPECT_EQ(decode(c.data(), c.size(), sp), PacketStatus::bad_magic);
  for (std::uint16_t v : {0, 2, 0x100, 0xFFFF}) {
    SensorBytes sv = s;
    sv[4] = static_cast<std::uint8_t>(v);
    sv[5] = static_cast<std::uint8_t>(v >> 8);
    set_crc(sv);  // a well-formed packet of another version
    EXPECT_EQ(decode(sv.data(), sv.size(), sp), PacketStatus::wrong_version) << v;
    CommandBytes cv = c;
    cv[4] = static_cast<std::uint8_t>(v);
    cv[5] = static_cast<std::uint8_t>(v >> 8);
    set_crc(cv);
    EXPECT_EQ(decode(cv.data(), cv.size(), cp), PacketStatus::wrong_version) << v;
  }
}

TEST(Fuzz, NonFiniteRatesWithAValidCrcAreRejected) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::signaling_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  Receiver<CommandPacket> rx;
  std::uint64_t seq = 1;
  for (double v : bad) {
    for (int j = 0; j < 3; ++j) {
      CommandPacket c = example_command();
      c.seq = seq++;
      c.joint_rate_rad_s[j] = v;
      CommandBytes b;
      encode(c, b);  // encode writes what it is given: the receiver is the one that refuses
      CommandPacket out;
      EXPECT_EQ(rx.receive(b.data(), b.size(), out), PacketStatus::non_finite);
    }
  }
  EXPECT_EQ(rx.counters().of(PacketStatus::non_finite), 15u);
  EXPECT_EQ(rx.counters().accepted(), 0u);
  EXPECT_EQ(rx.guard().newest(), 0u);  // a rejected packet does not move the sequence
}

TEST(Fuzz, FieldsOutsideTheirRangeAreBadField) {
  const auto sensor_with = [](auto change) {
    SensorBytes b;
    encode(example_sensor(), b);
    change(b);
    set_crc(b);
    SensorPacket p;
    return decode(b.data(), b.size(), p);
  };
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[8] = 0; }), PacketStatus::bad_field);          // seq 0
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[6] |= 0x04; }), PacketStatus::bad_field);      // unknown flag
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[45] |= 0x02; }), PacketStatus::bad_field);     // status bit 9
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[46] = 2; }), PacketStatus::bad_field);         // e-stop byte
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[47] = 1; }), PacketStatus::bad_field);         // reserved
  EXPECT_EQ(sensor_with([](SensorBytes& b) { b[6] &= ~0x02; }), PacketStatus::bad_field);     // accel w/o flag
  const auto command_with = [](auto change) {
    CommandBytes b;
    encode(example_command(), b);
    change(b);
    set_crc(b);
    CommandPacket p;
    return decode(b.data(), b.size(), p);
  };
  EXPECT_EQ(command_with([](CommandBytes& b) { b[8] = 0; b[9] = 0; }), PacketStatus::bad_field);   // seq 0
  EXPECT_EQ(command_with([](CommandBytes& b) { b[16] = 0; }), PacketStatus::bad_field);            // answers 0
  EXPECT_EQ(command_with([](CommandBytes& b) { b[56] = 0x08; }), PacketStatus::bad_field);         // enable bit 3
  EXPECT_EQ(command_with([](CommandBytes& b) { b[6] = 1; }), PacketStatus::bad_field);             // flags
  for (std::size_t i = 57; i < 60; ++i)
    EXPECT_EQ(command_with([i](CommandBytes& b) { b[i] = 0x80; }), PacketStatus::bad_field) << i;
}

TEST(Sequence, ReplayedReorderedAndStaleAreClassified) {
  SequenceGuard g;
  EXPECT_EQ(g.check(5), PacketStatus::ok);
  EXPECT_EQ(g.check(5), PacketStatus::replayed);
  EXPECT_EQ(g.check(7), PacketStatus::ok);       // 6 skipped
  EXPECT_EQ(g.check(6), PacketStatus::out_of_order);
  EXPECT_EQ(g.check(6), PacketStatus::replayed);  // the late one, again
  EXPECT_EQ(g.check(5), PacketStatus::replayed);
  EXPECT_EQ(g.check(4), PacketStatus::out_of_order);  // never seen (before the first accepted)
  EXPECT_EQ(g.check(8), PacketStatus::ok);
  EXPECT_EQ(g.check(8 + SequenceGuard::kWindow + 10), PacketStatus::ok);
  EXPECT_EQ(g.check(8), PacketStatus::stale);
  EXPECT_EQ(g.check(11 + SequenceGuard::kWindow), PacketStatus::out_of_order);
  EXPECT_EQ(g.newest(), 18 + SequenceGuard::kWindow);
  EXPECT_EQ(g.skipped(), 1u + SequenceGuard::kWindow + 9);
  g.reset();
  EXPECT_EQ(g.check(1), PacketStatus::ok);
}

TEST(Sequence, WindowEdgesAndHugeJumps) {
  SequenceGuard g;
  ASSERT_EQ(g.check(100), PacketStatus::ok);
  ASSERT_EQ(g.check(100 + SequenceGuard::kWindow), PacketStatus::ok);  // 100 is now the window's oldest
  EXPECT_EQ(g.check(100), PacketStatus::replayed);
  EXPECT_EQ(g.check(99), PacketStatus::stale);
  ASSERT_EQ(g.check(std::numeric_limits<std::uint64_t>::max()), PacketStatus::ok);
  EXPECT_EQ(g.check(std::numeric_limits<std::uint64_t>::max()), PacketStatus::replayed);
  EXPECT_EQ(g.check(1), PacketStatus::stale);
}

TEST(Sequence, ReceiverCountsReplaysAndReordersFromAShuffledStream) {
  // Seqs 1..200 sent; the wire swaps neighbours and repeats some; each class is counted exactly.
  Receiver<CommandPacket> rx;
  std::vector<std::uint64_t> wire;
  for (std::uint64_t s = 1; s <= 200; s += 2) {
    wire.push_back(s + 1);  // overtakes s
    wire.push_back(s);
    if (s % 10 == 1) wire.push_back(s + 1);  // duplicated
  }
  for (std::uint64_t s : wire) {
    CommandPacket c = example_command();
    c.seq = s;
    CommandBytes b;
    encode(c, b);
    CommandPacket out;
    rx.receive(b.data(), b.size(), out);
  }
  EXPECT_EQ(rx.counters().accepted(), 100u);
  EXPECT_EQ(rx.counters().of(PacketStatus::out_of_order), 100u);
  EXPECT_EQ(rx.counters().of(PacketStatus::replayed), 20u);
  EXPECT_EQ(rx.counters().rejected(), 120u);
  EXPECT_EQ(rx.counters().to_string(), "accepted=100 rejected=120 replayed=20 out_of_order=100");
}

TEST(Answer, OnlyRecentSensorPacketsWithTheirTimestamp) {
  AnswerCheck check(3);
  CommandPacket c = example_command();
  c.answers_seq = 1;
  c.answers_robot_time_ns = 1000;
  EXPECT_EQ(check.check(c), PacketStatus::unknown_answer);  // nothing sent yet
  for (std::uint64_t s = 1; s <= 10; ++s) check.sent(s, 1000 * s);
  for (std::uint64_t a : {8, 9, 10}) {
    c.answers_seq = a;
    c.answers_robot_time_ns = 1000 * a;
    EXPECT_EQ(check.check(c), PacketStatus::ok) << a;
  }
  c.answers_seq = 7;
  c.answers_robot_time_ns = 7000;
  EXPECT_EQ(check.check(c), PacketStatus::late_answer);
  c.answers_seq = 11;
  c.answers_robot_time_ns = 11000;
  EXPECT_EQ(check.check(c), PacketStatus::unknown_answer);  // from the future
  c.answers_seq = 10;
  c.answers_robot_time_ns = 9999;
  EXPECT_EQ(check.check(c), PacketStatus::unknown_answer);  // right seq, wrong time
}

TEST(Status, EveryStatusHasADistinctName) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < kPacketStatusCount; ++i) names.push_back(to_string(static_cast<PacketStatus>(i)));
  EXPECT_EQ(names.front(), "ok");
  EXPECT_EQ(names.back(), "late_answer");
  std::sort(names.begin(), names.end());
  EXPECT_EQ(std::unique(names.begin(), names.end()), names.end());
  PacketCounters c;
  EXPECT_EQ(c.to_string(), "accepted=0 rejected=0");
}

TEST(RealTime, EncodeDecodeAndReceiveNeverAllocate) {
  SensorBytes sb;
  CommandBytes cb;
  Receiver<SensorPacket> sensors;
  Receiver<CommandPacket> commands;
  AnswerCheck answers(3);
  const std::uint64_t before = trep::bench::allocation_count();
  for (std::uint64_t k = 1; k <= 1000; ++k) {
    SensorPacket s = example_sensor();
    s.seq = k;
    encode(s, sb);
    answers.sent(k, s.robot_time_ns);
    SensorPacket s_out;
    sensors.receive(sb.data(), sb.size(), s_out);
    CommandPacket c = example_command();
    c.seq = k;
    c.answers_seq = k;
    c.answers_robot_time_ns = s.robot_time_ns;
    encode(c, cb);
    CommandPacket c_out;
    commands.receive(cb.data(), cb.size(), c_out, [&](const CommandPacket& p) { return answers.check(p); });
  }
  EXPECT_EQ(trep::bench::allocation_count() - before, 0u);
  EXPECT_EQ(sensors.counters().accepted(), 1000u);
  EXPECT_EQ(commands.counters().accepted(), 1000u);
}
