// trep::mcap writer/reader: round trips, CRC checks, truncation recovery, chunk bounds, the
// .active rename and refusal of non-MCAP input. The layout checks parse the bytes here, without
// the library's reader, so that the file format is checked against the spec independently.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "trep/components/temp_dir.hpp"
#include "trep/logger/mcap.hpp"

namespace mcap = trep::mcap;
namespace fs = std::filesystem;

namespace {

constexpr std::uint32_t kSeed = 20240611;  // every RNG of this file starts here
constexpr std::size_t kRoundTripMessages = 3000;
constexpr std::size_t kMaxPayload = 700;            // random payload sizes are in [0, kMaxPayload]
constexpr std::size_t kSmallChunkBytes = 8 * 1024;  // forces many chunks in small files
constexpr int kTruncationCuts = 50;
constexpr int kCorruptionTrials = 25;
constexpr std::uint64_t kMessagePeriodNs = 1'000'000;   // 1 kHz
constexpr std::size_t kMessageRecordOverhead = 9 + 22;  // record prefix + Message fields before data
constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

using trep::TempDir;

std::vector<std::uint8_t> slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void spit(const std::string& path, const std::vector<std::uint8_t>& bytes, std::size_t n) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(n));
}

std::uint16_t u16(const std::vector<std::uint8_t>& b, std::size_t at) {
  return static_cast<std::uint16_t>(b.at(at) | (b.at(at + 1) << 8));
}
std::uint32_t u32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return static_cast<std::uint32_t>(u16(b, at)) | (static_cast<std::uint32_t>(u16(b, at + 2)) << 16);
}
std::uint64_t u64(const std::vector<std::uint8_t>& b, std::size_t at) {
  return static_cast<std::uint64_t>(u32(b, at)) | (static_cast<std::uint64_t>(u32(b, at + 4)) << 32);
}
std::uint32_t crc(const std::vector<std::uint8_t>& b, std::size_t from, std::size_t to) {
  return static_cast<std::uint32_t>(crc32_z(0, b.data() + from, to - from));
}

// Top-level records of a file, parsed here: opcode, offset of the opcode, content offset/length.
struct Rec {
  std::uint8_t op;
  std::size_t offset, content, length;
  std::size_t end() const { return content + length; }
};
// Whole records after the magic, up to and including the Footer (or up to the cut).
std::vector<Rec> records_of(const std::vector<std::uint8_t>& b) {
  std::vector<Rec> out;
  std::size_t at = 8;
  while (at + 9 <= b.size()) {
    const std::uint64_t len = u64(b, at + 1);
    if (len > b.size() - at - 9) break;
    out.push_back({b[at], at, at + 9, static_cast<std::size_t>(len)});
    at += 9 + len;
    if (out.back().op == 0x02) break;
  }
  return out;
}

struct ChunkLayout {
  std::size_t offset, end;  // the chunk record
  std::uint64_t messages;   // from the Message Index records that follow it
  std::uint64_t start_time, end_time, uncompressed_size;
};
std::vector<ChunkLayout> chunks_of(const std::vector<std::uint8_t>& b) {
  std::vector<ChunkLayout> chunks;
  for (const Rec& r : records_of(b)) {
    if (r.op == 0x06) {
      chunks.push_back({r.offset, r.end(), 0, u64(b, r.content), u64(b, r.content + 8), u64(b, r.content + 16)});
    } else if (r.op == 0x07 && !chunks.empty()) {
      chunks.back().messages += u32(b, r.content + 2) / 16;
    }
  }
  return chunks;
}

struct Written {
  std::vector<mcap::Schema> schemas;
  std::vector<mcap::Channel> channels;
  std::vector<mcap::Message> messages;
  mcap::Writer::Stats stats;
};

// Three schemas (one with binary data), four channels (one without schema), messages with random
// payloads and log times that mostly advance but sometimes step back.
Written write_sample(const std::string& path, const mcap::WriterOptions& options, std::size_t count,
                     std::uint32_t seed = kSeed) {
  std::mt19937 rng(seed);
  Written w;
  mcap::Writer writer(path, options);
  const std::string binary("\x00\x01\xff\x7f schema\x00", 11);
  w.schemas.push_back({writer.add_schema("trep::PlantState", "omgidl", "struct PlantState { double q[3]; };"),
                       "trep::PlantState", "omgidl", "struct PlantState { double q[3]; };"});
  w.schemas.push_back({writer.add_schema("blob", "x-binary", binary), "blob", "x-binary", binary});
  w.schemas.push_back({writer.add_schema("empty", "", ""), "empty", "", ""});
  const std::map<std::string, std::string> meta{{"qos", "reliable"}, {"type", "trep::PlantState"}, {"", "empty key"}};
  w.channels.push_back({writer.add_channel(w.schemas[0].id, "trep/plant/state", "cdr", meta), w.schemas[0].id,
                        "trep/plant/state", "cdr", meta});
  w.channels.push_back(
      {writer.add_channel(w.schemas[1].id, "trep/blob", "x-raw", {}), w.schemas[1].id, "trep/blob", "x-raw", {}});
  w.channels.push_back(
      {writer.add_channel(0, "no/schema", "json", {{"k", "v"}}), 0, "no/schema", "json", {{"k", "v"}}});
  std::uniform_int_distribution<std::size_t> size_dist(0, kMaxPayload);
  std::uniform_int_distribution<int> byte_dist(0, 255);
  std::uniform_int_distribution<int> step_dist(-15, 10);  // steps of -0.5 .. 2 periods
  std::uint64_t t = 1'000'000'000'000;
  for (std::size_t i = 0; i < count; ++i) {
    if (i == count / 2) {  // a channel registered mid-file
      w.channels.push_back(
          {writer.add_channel(w.schemas[2].id, "late/channel", "cdr", {}), w.schemas[2].id, "late/channel", "cdr", {}});
    }
    mcap::Message m;
    m.channel_id = w.channels[i % w.channels.size()].id;
    m.sequence = static_cast<std::uint32_t>(i * 7);
    t += static_cast<std::uint64_t>(static_cast<std::int64_t>(kMessagePeriodNs) * step_dist(rng) / 10 +
                                    static_cast<std::int64_t>(kMessagePeriodNs));
    m.log_time_ns = t;
    m.publish_time_ns = t - 12345;
    m.data.resize(size_dist(rng));
    for (auto& byte : m.data) byte = static_cast<std::uint8_t>(byte_dist(rng) & 0x0f);  // compressible
    writer.write(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data.data(), m.data.size());
    w.messages.push_back(std::move(m));
  }
  writer.close();
  w.stats = writer.stats();
  return w;
}

struct ReadBack {
  mcap::FileInfo info;
  std::vector<mcap::Message> messages;
};
ReadBack read_all(const std::string& path) {
  ReadBack r;
  r.info = mcap::read_file(path, [&](const mcap::Channel& c, const mcap::Message& m) {
    EXPECT_EQ(c.id, m.channel_id);
    r.messages.push_back(m);
  });
  return r;
}

void expect_same_message(const mcap::Message& a, const mcap::Message& b, std::size_t i) {
  EXPECT_EQ(a.channel_id, b.channel_id) << "message " << i;
  EXPECT_EQ(a.sequence, b.sequence) << "message " << i;
  EXPECT_EQ(a.log_time_ns, b.log_time_ns) << "message " << i;
  EXPECT_EQ(a.publish_time_ns, b.publish_time_ns) << "message " << i;
  EXPECT_EQ(a.data, b.data) << "message " << i;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const mcap::McapError& e) {
    return e.what();
  }
  return "";
}

mcap::WriterOptions options_for(mcap::Compression c, std::size_t chunk = kSmallChunkBytes) {
  mcap::WriterOptions o;
  o.compression = c;
  o.chunk_size_bytes = chunk;
  o.profile = "x-trep";
  return o;
}

const char* name_of(mcap::Compression c) { return mcap::compression_name(c); }

class McapCompression : public ::testing::TestWithParam<mcap::Compression> {};

}  // namespace

TEST(Mcap, ParseCompression) {
  EXPECT_EQ(mcap::parse_compression("zstd"), mcap::Compression::Zstd);
  EXPECT_EQ(mcap::parse_compression("lz4"), mcap::Compression::Lz4);
  EXPECT_EQ(mcap::parse_compression("none"), mcap::Compression::None);
  EXPECT_THROW(mcap::parse_compression("gzip"), std::invalid_argument);
  EXPECT_THROW(mcap::parse_compression("ZSTD"), std::invalid_argument);
}

TEST_P(McapCompression, RoundTripKeepsEveryField) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("round.mcap");
  const Written w = write_sample(path, options_for(GetParam()), kRoundTripMessages);
  const ReadBack r = read_all(path);
  EXPECT_TRUE(r.info.complete) << r.info.error;
  EXPECT_EQ(r.info.error, "");
  EXPECT_EQ(r.info.compression, name_of(GetParam()));
  EXPECT_EQ(r.info.profile, "x-trep");
  EXPECT_EQ(r.info.library, "trep-logger");
  ASSERT_EQ(r.info.schemas.size(), w.schemas.size());
  for (std::size_t i = 0; i < w.schemas.size(); ++i) {
    EXPECT_EQ(r.info.schemas[i].id, w.schemas[i].id);
    EXPECT_EQ(r.info.schemas[i].name, w.schemas[i].name);
    EXPECT_EQ(r.info.schemas[i].encoding, w.schemas[i].encoding);
    EXPECT_EQ(r.info.schemas[i].data, w.schemas[i].data);
  }
  ASSERT_EQ(r.info.channels.size(), w.channels.size());
  for (std::size_t i = 0; i < w.channels.size(); ++i) {
    EXPECT_EQ(r.info.channels[i].id, w.channels[i].id);
    EXPECT_EQ(r.info.channels[i].schema_id, w.channels[i].schema_id);
    EXPECT_EQ(r.info.channels[i].topic, w.channels[i].topic);
    EXPECT_EQ(r.info.channels[i].message_encoding, w.channels[i].message_encoding);
    EXPECT_EQ(r.info.channels[i].metadata, w.channels[i].metadata);
  }
  ASSERT_EQ(r.messages.size(), w.messages.size());
  for (std::size_t i = 0; i < w.messages.size(); ++i) expect_same_message(r.messages[i], w.messages[i], i);
  std::map<std::uint16_t, std::uint64_t> counts;
  std::uint64_t lo = ~0ull, hi = 0;
  for (const auto& m : w.messages) {
    ++counts[m.channel_id];
    lo = std::min(lo, m.log_time_ns);
    hi = std::max(hi, m.log_time_ns);
  }
  EXPECT_EQ(r.info.message_count, counts);
  EXPECT_EQ(r.info.messages, w.messages.size());
  EXPECT_EQ(r.info.start_time_ns, lo);
  EXPECT_EQ(r.info.end_time_ns, hi);
  EXPECT_EQ(r.info.chunks, w.stats.chunks);
  EXPECT_GT(w.stats.chunks, 10u);
  EXPECT_EQ(w.stats.messages, w.messages.size());
  EXPECT_EQ(w.stats.messages_per_channel, counts);
  EXPECT_EQ(w.stats.file_bytes, fs::file_size(path));
  EXPECT_EQ(r.info.valid_bytes, fs::file_size(path));
}

// The bytes, parsed here, against the spec: magic, Header first, Message Index records right after
// each chunk, DataEnd with the CRC of everything before it, the summary grouped by opcode with
// Summary Offsets, and the Footer's summary_crc over summary_start..summary_offset_start field.
TEST_P(McapCompression, LayoutFollowsTheSpec) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("layout.mcap");
  const Written w = write_sample(path, options_for(GetParam()), kRoundTripMessages / 3);
  const std::vector<std::uint8_t> b = slurp(path);
  ASSERT_GT(b.size(), 16u);
  EXPECT_TRUE(std::equal(kMagic, kMagic + 8, b.begin()));
  EXPECT_TRUE(std::equal(kMagic, kMagic + 8, b.end() - 8));
  const std::vector<Rec> recs = records_of(b);
  ASSERT_FALSE(recs.empty());
  EXPECT_EQ(recs.front().op, 0x01);
  ASSERT_EQ(recs.back().op, 0x02);
  EXPECT_EQ(recs.back().end() + 8, b.size());
  ASSERT_EQ(recs.back().length, 20u);

  const std::size_t footer = recs.back().offset;
  const std::uint64_t summary_start = u64(b, footer + 9), summary_offset_start = u64(b, footer + 17);
  const std::uint32_t summary_crc = u32(b, footer + 25);
  EXPECT_EQ(summary_crc, crc(b, summary_start, footer + 1 + 8 + 8 + 8));

  std::size_t data_end = 0;
  std::map<std::size_t, std::size_t> by_offset;  // record offset -> index
  for (std::size_t i = 0; i < recs.size(); ++i) by_offset[recs[i].offset] = i;
  for (std::size_t i = 0; i < recs.size(); ++i) {
    if (recs[i].op == 0x0f) {
      data_end = i;
      break;
    }
  }
  ASSERT_NE(data_end, 0u);
  EXPECT_EQ(recs[data_end].length, 4u);
  EXPECT_EQ(u32(b, recs[data_end].content), crc(b, 0, recs[data_end].offset));
  EXPECT_EQ(recs[data_end].end(), summary_start);

  // Data section: only allowed records; no top-level messages; Message Index only after a chunk.
  std::vector<std::size_t> chunk_recs;
  for (std::size_t i = 1; i < data_end; ++i) {
    const std::uint8_t op = recs[i].op;
    EXPECT_TRUE(op == 0x03 || op == 0x04 || op == 0x06 || op == 0x07) << "opcode " << int(op);
    if (op == 0x07) {
      EXPECT_TRUE(recs[i - 1].op == 0x06 || recs[i - 1].op == 0x07);
    }
    if (op == 0x06) {
      chunk_recs.push_back(i);
      const std::size_t c = recs[i].content;
      const std::uint32_t clen = u32(b, c + 28);
      const std::string compression(b.begin() + c + 32, b.begin() + c + 32 + clen);
      EXPECT_EQ(compression, name_of(GetParam()));
      const std::uint64_t records_len = u64(b, c + 32 + clen);
      EXPECT_EQ(c + 32 + clen + 8 + records_len, recs[i].end());
      EXPECT_NE(u32(b, c + 24), 0u);  // uncompressed_crc present
      ASSERT_LT(i + 1, data_end);
      EXPECT_EQ(recs[i + 1].op, 0x07);  // each chunk here has messages, so it has Message Index records
    }
  }
  ASSERT_EQ(chunk_recs.size(), w.stats.chunks);

  // Summary: groups in order Schema, Channel, Statistics, Chunk Index, then Summary Offsets.
  std::vector<std::uint8_t> group_order;
  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;  // opcode -> start, length
  std::size_t chunk_index_count = 0;
  for (std::size_t i = data_end + 1; i + 1 < recs.size(); ++i) {
    const Rec& r = recs[i];
    if (group_order.empty() || group_order.back() != r.op) {
      group_order.push_back(r.op);
      groups[r.op] = {r.offset, 0};
    }
    groups[r.op].second += 9 + r.length;
    EXPECT_EQ(r.op == 0x0e, r.offset >= summary_offset_start) << "record at " << r.offset;
    if (r.op == 0x08) {
      // ChunkIndex: start, end, chunk_start_offset, chunk_length, message_index_offsets,
      // message_index_length, compression, compressed_size, uncompressed_size.
      ASSERT_LT(chunk_index_count, chunk_recs.size());
      const Rec& chunk = recs[chunk_recs[chunk_index_count++]];
      const std::size_t c = r.content;
      EXPECT_EQ(u64(b, c), u64(b, chunk.content));
      EXPECT_EQ(u64(b, c + 8), u64(b, chunk.content + 8));
      EXPECT_EQ(u64(b, c + 16), chunk.offset);
      EXPECT_EQ(u64(b, c + 24), 9 + chunk.length);
      const std::uint32_t map_len = u32(b, c + 32);
      ASSERT_EQ(map_len % 10, 0u);
      std::size_t index_bytes = 0, index_start = ~std::size_t{0};
      for (std::size_t e = 0; e < map_len; e += 10) {
        const std::uint16_t channel = u16(b, c + 36 + e);
        const std::uint64_t offset = u64(b, c + 36 + e + 2);
        ASSERT_EQ(by_offset.count(offset), 1u);
        const Rec& mi = recs[by_offset[offset]];
        EXPECT_EQ(mi.op, 0x07);
        EXPECT_EQ(u16(b, mi.content), channel);
        index_bytes += 9 + mi.length;
        index_start = std::min<std::size_t>(index_start, offset);
      }
      EXPECT_EQ(index_start, chunk.end());
      EXPECT_EQ(u64(b, c + 36 + map_len), index_bytes);
      const std::uint32_t clen = u32(b, c + 36 + map_len + 8);
      const std::size_t after = c + 36 + map_len + 12 + clen;
      const std::uint32_t chunk_clen = u32(b, chunk.content + 28);
      EXPECT_EQ(u64(b, after), u64(b, chunk.content + 32 + chunk_clen));  // compressed_size
      EXPECT_EQ(u64(b, after + 8), u64(b, chunk.content + 16));           // uncompressed_size
      EXPECT_EQ(after + 16, r.end());
    }
    if (r.op == 0x0b) {
      // Statistics: message_count, schema_count, channel_count, attachments, metadata, chunks,
      // start, end, channel_message_counts.
      const std::size_t c = r.content;
      EXPECT_EQ(u64(b, c), w.messages.size());
      EXPECT_EQ(u16(b, c + 8), w.schemas.size());
      EXPECT_EQ(u32(b, c + 10), w.channels.size());
      EXPECT_EQ(u32(b, c + 22), w.stats.chunks);
      const std::uint32_t map_len = u32(b, c + 42);
      std::map<std::uint16_t, std::uint64_t> counts;
      for (std::size_t e = 0; e < map_len; e += 10) counts[u16(b, c + 46 + e)] = u64(b, c + 46 + e + 2);
      EXPECT_EQ(counts, w.stats.messages_per_channel);
      EXPECT_EQ(c + 46 + map_len, r.end());
    }
    if (r.op == 0x0e) {
      const std::uint8_t group = b[r.content];
      ASSERT_EQ(groups.count(group), 1u);
      EXPECT_EQ(u64(b, r.content + 1), groups[group].first);
      EXPECT_EQ(u64(b, r.content + 9), groups[group].second);
    }
  }
  EXPECT_EQ(chunk_index_count, chunk_recs.size());
  EXPECT_EQ(group_order, (std::vector<std::uint8_t>{0x03, 0x04, 0x0b, 0x08, 0x0e}));
  EXPECT_EQ(groups[0x0e].first, summary_offset_start);
}

// A flipped byte inside a chunk's records is caught by the chunk CRC (or by the decompressor):
// the chunk is skipped, the rest is read, and the file is reported incomplete.
TEST_P(McapCompression, CorruptChunkIsReportedNotFatal) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("good.mcap"), bad = dir.file("bad.mcap");
  const Written w = write_sample(path, options_for(GetParam()), kRoundTripMessages / 3);
  const std::vector<std::uint8_t> good = slurp(path);
  const std::vector<ChunkLayout> chunks = chunks_of(good);
  ASSERT_GT(chunks.size(), 3u);
  std::mt19937 rng(kSeed);
  for (int trial = 0; trial < kCorruptionTrials; ++trial) {
    const std::size_t k = std::uniform_int_distribution<std::size_t>(0, chunks.size() - 1)(rng);
    // Somewhere in the records field (the last quarter of the chunk record is always records).
    const std::size_t len = chunks[k].end - chunks[k].offset;
    const std::size_t at = std::uniform_int_distribution<std::size_t>(chunks[k].end - len / 4, chunks[k].end - 1)(rng);
    std::vector<std::uint8_t> b = good;
    b[at] ^= static_cast<std::uint8_t>(std::uniform_int_distribution<int>(1, 255)(rng));
    spit(bad, b, b.size());
    mcap::FileInfo info;
    ASSERT_NO_THROW(info = mcap::read_file(bad)) << "trial " << trial;
    EXPECT_FALSE(info.complete) << "trial " << trial;
    EXPECT_NE(info.error.find("chunk"), std::string::npos) << info.error;
    EXPECT_EQ(info.error.find('\n'), std::string::npos);
    EXPECT_EQ(info.corrupt_chunks, 1u) << "trial " << trial;
    EXPECT_EQ(info.messages, w.messages.size() - chunks[k].messages) << "trial " << trial;
  }
}

// Flips outside the chunks are caught by the data section CRC (DataEnd) and the summary CRC.
TEST_P(McapCompression, DataAndSummaryCrcsAreChecked) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("good.mcap"), bad = dir.file("bad.mcap");
  write_sample(path, options_for(GetParam()), kRoundTripMessages / 10);
  const std::vector<std::uint8_t> good = slurp(path);
  const std::vector<Rec> recs = records_of(good);
  std::size_t channel_at = 0, summary_at = 0;
  for (const Rec& r : recs) {
    if (r.op == 0x04 && channel_at == 0) channel_at = r.content + 8;  // inside the topic string
    if (r.op == 0x0b) summary_at = r.content;                         // Statistics message_count
  }
  ASSERT_NE(channel_at, 0u);
  ASSERT_NE(summary_at, 0u);
  for (std::size_t at : {channel_at, summary_at}) {
    std::vector<std::uint8_t> b = good;
    b[at] ^= 0x20;
    spit(bad, b, b.size());
    mcap::FileInfo info;
    ASSERT_NO_THROW(info = mcap::read_file(bad));
    EXPECT_FALSE(info.complete);
    EXPECT_NE(info.error.find("CRC"), std::string::npos) << info.error;
  }
}

// Cut at random offsets, a file reads up to its last whole chunk, and recover() rewrites exactly
// the messages of the whole chunks into a complete file.
TEST_P(McapCompression, TruncatedFileIsRecoveredUpToItsLastWholeChunk) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("full.mcap"), cut = dir.file("cut.mcap.active"), out = dir.file("cut.mcap");
  const Written w = write_sample(path, options_for(GetParam()), kRoundTripMessages / 2);
  const std::vector<std::uint8_t> full = slurp(path);
  const std::vector<ChunkLayout> chunks = chunks_of(full);
  ASSERT_GT(chunks.size(), 5u);
  std::mt19937 rng(kSeed);
  std::vector<std::size_t> cuts{1, 7, 8, 9, 20, chunks.front().end, chunks.back().end};
  while (cuts.size() < static_cast<std::size_t>(kTruncationCuts))
    cuts.push_back(std::uniform_int_distribution<std::size_t>(1, full.size() - 1)(rng));
  for (std::size_t n : cuts) {
    spit(cut, full, n);
    std::uint64_t expected = 0, whole = 0;
    for (const ChunkLayout& c : chunks) {
      if (c.end <= n) {
        expected += c.messages;
        ++whole;
      }
    }
    const ReadBack r = read_all(cut);
    EXPECT_FALSE(r.info.complete) << "cut " << n;
    EXPECT_EQ(r.info.messages, expected) << "cut " << n;
    EXPECT_LE(r.info.valid_bytes, n);
    mcap::RecoverReport report;
    ASSERT_NO_THROW(report = mcap::recover(cut, out, options_for(GetParam()))) << "cut " << n;
    EXPECT_EQ(report.messages, expected) << "cut " << n;
    EXPECT_EQ(report.chunks, whole) << "cut " << n;
    const ReadBack rec = read_all(out);
    EXPECT_TRUE(rec.info.complete) << "cut " << n << ": " << rec.info.error;
    ASSERT_EQ(rec.messages.size(), expected) << "cut " << n;
    for (std::size_t i = 0; i < rec.messages.size(); ++i) expect_same_message(rec.messages[i], w.messages[i], i);
    if (n > chunks.front().offset) {  // the channel records precede the first chunk
      EXPECT_EQ(rec.info.channels.size(), r.info.channels.size());
      EXPECT_EQ(rec.info.profile, "x-trep");
    }
    EXPECT_FALSE(fs::exists(out + ".recover"));
  }
}

INSTANTIATE_TEST_SUITE_P(AllCompressions, McapCompression,
                         ::testing::Values(mcap::Compression::Zstd, mcap::Compression::Lz4, mcap::Compression::None),
                         [](const auto& info) {
                           return std::string(info.param == mcap::Compression::None ? "none" : name_of(info.param));
                         });

// A writer killed without close() leaves `.active` with every flushed chunk; recover() (here
// writing over the final name, as the recorder does) keeps exactly those.
TEST(Mcap, KilledWriterIsRecoveredFromItsActiveFile) {
  constexpr int kBatches = 5;
  constexpr int kPerBatch = 40;
  TempDir dir("test_mcap");
  const std::string path = dir.file("killed.mcap");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      mcap::Writer writer(path, options_for(mcap::Compression::Zstd, 1 << 20));
      const std::uint16_t ch = writer.add_channel(0, "t", "raw", {});
      const std::uint8_t payload[32] = {1, 2, 3};
      for (int b = 0; b < kBatches; ++b) {
        for (int i = 0; i < kPerBatch; ++i)
          writer.write(ch, b * kPerBatch + i, static_cast<std::uint64_t>(b * kPerBatch + i), 0, payload,
                       sizeof payload);
        writer.flush();
      }
      writer.write(ch, 999, 999, 0, payload, sizeof payload);  // in the open chunk: lost
      _exit(0);                                                // no close(), no destructors
    } catch (...) {
      _exit(1);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  ASSERT_TRUE(fs::exists(path + ".active"));
  ASSERT_FALSE(fs::exists(path));
  const mcap::FileInfo partial = mcap::read_file(path + ".active");
  EXPECT_FALSE(partial.complete);
  EXPECT_EQ(partial.messages, static_cast<std::uint64_t>(kBatches * kPerBatch));
  const mcap::RecoverReport report = mcap::recover(path + ".active", path);
  EXPECT_EQ(report.messages, static_cast<std::uint64_t>(kBatches * kPerBatch));
  EXPECT_EQ(report.chunks, static_cast<std::uint64_t>(kBatches));
  EXPECT_EQ(report.dropped_bytes, 0u);  // flushed chunks end on record boundaries
  const mcap::FileInfo info = mcap::read_file(path);
  EXPECT_TRUE(info.complete) << info.error;
  EXPECT_EQ(info.messages, static_cast<std::uint64_t>(kBatches * kPerBatch));
  ASSERT_EQ(info.channels.size(), 1u);
  EXPECT_EQ(info.channels[0].topic, "t");
  // The input was read to the end before the output replaced anything.
  EXPECT_TRUE(fs::exists(path + ".active"));
}

TEST(Mcap, RecoverCanRewriteAFileInPlace) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("inplace.mcap");
  const Written w = write_sample(path, options_for(mcap::Compression::Lz4), kRoundTripMessages / 10);
  const mcap::RecoverReport report = mcap::recover(path, path, options_for(mcap::Compression::Zstd));
  EXPECT_EQ(report.messages, w.messages.size());
  EXPECT_EQ(report.dropped_bytes, 0u);
  const ReadBack r = read_all(path);
  EXPECT_TRUE(r.info.complete) << r.info.error;
  EXPECT_EQ(r.info.compression, "zstd");
  ASSERT_EQ(r.messages.size(), w.messages.size());
  for (std::size_t i = 0; i < w.messages.size(); ++i) expect_same_message(r.messages[i], w.messages[i], i);
}

// What a file holds is reported, not assumed: ours has a summary with statistics and a chunk index;
// the same data section ended by a Footer without a summary (valid MCAP, e.g. another tool's) is
// complete but not indexed; recover reports the input's and the output's chunks apart.
TEST(Mcap, ReportsWhetherAFileHasASummaryAndAnIndex) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("indexed.mcap");
  const Written w = write_sample(path, options_for(mcap::Compression::Zstd, 1 << 20), kRoundTripMessages / 10);
  const mcap::FileInfo indexed = mcap::read_file(path);
  ASSERT_TRUE(indexed.complete) << indexed.error;
  EXPECT_TRUE(indexed.has_summary);
  EXPECT_TRUE(indexed.has_statistics);
  EXPECT_TRUE(indexed.has_chunk_index);

  std::vector<std::uint8_t> bytes = slurp(path);
  std::size_t data_end_stop = 0;
  for (const Rec& r : records_of(bytes))
    if (r.op == 0x0f) data_end_stop = r.end();
  ASSERT_NE(data_end_stop, 0u);
  bytes.resize(data_end_stop);
  const std::uint8_t footer[] = {0x02, 20, 0, 0, 0, 0, 0, 0, 0};  // Footer, length 20: summary_start, offsets, crc all 0
  bytes.insert(bytes.end(), footer, footer + sizeof footer);
  bytes.insert(bytes.end(), 20, 0);
  bytes.insert(bytes.end(), kMagic, kMagic + sizeof kMagic);
  const std::string bare = dir.file("bare.mcap");
  spit(bare, bytes, bytes.size());
  const mcap::FileInfo plain = mcap::read_file(bare);
  EXPECT_TRUE(plain.complete) << plain.error;
  EXPECT_FALSE(plain.has_summary);
  EXPECT_FALSE(plain.has_chunk_index);
  EXPECT_EQ(plain.messages, w.messages.size());

  mcap::WriterOptions small = options_for(mcap::Compression::Zstd);
  small.chunk_size_bytes = kSmallChunkBytes;
  const mcap::RecoverReport report = mcap::recover(bare, dir.file("rechunked.mcap"), small);
  EXPECT_EQ(report.chunks, indexed.chunks);
  EXPECT_EQ(report.output_chunks, mcap::read_file(dir.file("rechunked.mcap")).chunks);
  EXPECT_GT(report.output_chunks, report.chunks);
}

// Size bound: a chunk closes once its records reach chunk_size_bytes, so every chunk but the last
// holds ceil(size / record) messages.
TEST(Mcap, ChunkSizeBoundIsHonoured) {
  constexpr std::size_t kChunkBytes = 10'000;
  constexpr std::size_t kPayload = 200;
  constexpr std::size_t kMessages = 1000;
  constexpr std::size_t kRecord = kMessageRecordOverhead + kPayload;
  constexpr std::size_t kPerChunk = (kChunkBytes + kRecord - 1) / kRecord;
  TempDir dir("test_mcap");
  const std::string path = dir.file("size.mcap");
  mcap::WriterOptions o = options_for(mcap::Compression::Zstd, kChunkBytes);
  o.chunk_duration_ns = ~0ull;
  {
    mcap::Writer writer(path, o);
    const std::uint16_t ch = writer.add_channel(0, "t", "raw", {});
    std::vector<std::uint8_t> payload(kPayload, 0x5a);
    for (std::size_t i = 0; i < kMessages; ++i) writer.write(ch, 0, i, i, payload.data(), payload.size());
    writer.close();
    EXPECT_EQ(writer.stats().chunks, (kMessages + kPerChunk - 1) / kPerChunk);
  }
  const std::vector<ChunkLayout> chunks = chunks_of(slurp(path));
  ASSERT_EQ(chunks.size(), (kMessages + kPerChunk - 1) / kPerChunk);
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    EXPECT_LT(chunks[i].uncompressed_size, kChunkBytes + kRecord);
    if (i + 1 < chunks.size()) {
      EXPECT_GE(chunks[i].uncompressed_size, kChunkBytes);
      EXPECT_EQ(chunks[i].messages, kPerChunk);
    }
  }
  EXPECT_EQ(mcap::read_file(path).chunks, chunks.size());
}

// Duration bound: no chunk spans more than chunk_duration_ns of log time, one that reaches it is
// closed, and a message that would stretch a chunk past it starts a new one.
TEST(Mcap, ChunkDurationBoundIsHonoured) {
  constexpr std::uint64_t kDurationNs = 100'000'000;
  constexpr std::uint64_t kStepNs = 1'000'000;
  constexpr std::size_t kMessages = 1000;
  constexpr std::size_t kPerChunk = kDurationNs / kStepNs + 1;  // t0 .. t0 + duration inclusive
  TempDir dir("test_mcap");
  const std::string path = dir.file("duration.mcap");
  mcap::WriterOptions o = options_for(mcap::Compression::Lz4, std::size_t{1} << 30);
  o.chunk_duration_ns = kDurationNs;
  std::uint64_t t = 0;
  {
    mcap::Writer writer(path, o);
    const std::uint16_t ch = writer.add_channel(0, "t", "raw", {});
    const std::uint8_t payload[16] = {};
    for (std::size_t i = 0; i < kMessages; ++i, t += kStepNs) writer.write(ch, 0, t, t, payload, sizeof payload);
    // Out of order: a step back within the bound stays, a jump past it opens a new chunk.
    writer.flush();
    writer.write(ch, 0, t, t, payload, sizeof payload);
    writer.write(ch, 0, t - kDurationNs / 2, t, payload, sizeof payload);
    writer.write(ch, 0, t + kDurationNs / 2 + 1, t, payload, sizeof payload);
    writer.close();
  }
  const std::vector<ChunkLayout> chunks = chunks_of(slurp(path));
  const std::size_t regular = (kMessages + kPerChunk - 1) / kPerChunk;
  ASSERT_EQ(chunks.size(), regular + 2);
  for (std::size_t i = 0; i < chunks.size(); ++i) {
    EXPECT_LE(chunks[i].end_time - chunks[i].start_time, kDurationNs) << "chunk " << i;
    if (i + 1 < regular) {
      EXPECT_EQ(chunks[i].messages, kPerChunk) << "chunk " << i;
    }
  }
  EXPECT_EQ(chunks[regular].messages, 2u);
  EXPECT_EQ(chunks[regular].start_time, t - kDurationNs / 2);
  EXPECT_EQ(chunks[regular + 1].messages, 1u);
  const mcap::FileInfo info = mcap::read_file(path);
  EXPECT_TRUE(info.complete) << info.error;
  EXPECT_EQ(info.start_time_ns, 0u);
  EXPECT_EQ(info.end_time_ns, t + kDurationNs / 2 + 1);
}

TEST(Mcap, ActiveFileIsRenamedOnClose) {
  TempDir dir("test_mcap");
  const std::string path = dir.file("rec.mcap");
  {
    mcap::Writer writer(path, {});
    EXPECT_EQ(writer.final_path(), path);
    EXPECT_TRUE(fs::exists(path + ".active"));
    EXPECT_FALSE(fs::exists(path));
    const std::uint16_t ch = writer.add_channel(0, "t", "raw", {});
    const std::uint8_t payload[4] = {1, 2, 3, 4};
    writer.write(ch, 1, 10, 10, payload, sizeof payload);
    EXPECT_TRUE(fs::exists(path + ".active"));
    writer.close();
    EXPECT_FALSE(fs::exists(path + ".active"));
    EXPECT_TRUE(fs::exists(path));
    EXPECT_NO_THROW(writer.close());  // idempotent
    EXPECT_FALSE(writer.is_open());
    EXPECT_THROW(writer.write(ch, 2, 11, 11, payload, sizeof payload), mcap::McapError);
  }
  EXPECT_TRUE(mcap::read_file(path).complete);
  // The destructor completes a file that was not closed.
  const std::string other = dir.file("dtor.mcap");
  {
    mcap::Writer writer(other, {});
    writer.add_channel(0, "t", "raw", {});
  }
  EXPECT_FALSE(fs::exists(other + ".active"));
  const mcap::FileInfo info = mcap::read_file(other);
  EXPECT_TRUE(info.complete) << info.error;
  EXPECT_EQ(info.messages, 0u);
  EXPECT_EQ(info.chunks, 0u);
  EXPECT_EQ(info.channels.size(), 1u);
  // discard() removes the active file and leaves no final file.
  const std::string dropped = dir.file("dropped.mcap");
  {
    mcap::Writer writer(dropped, {});
    writer.discard();
  }
  EXPECT_FALSE(fs::exists(dropped + ".active"));
  EXPECT_FALSE(fs::exists(dropped));
}

TEST(Mcap, FlushPushesTheOpenChunkToTheFile) {
  constexpr std::uint64_t kMaxAgeNs = 100'000'000;
  TempDir dir("test_mcap");
  const std::string path = dir.file("flush.mcap");
  mcap::Writer writer(path, options_for(mcap::Compression::Zstd, 1 << 20));
  const std::uint16_t ch = writer.add_channel(0, "t", "raw", {});
  const std::uint8_t payload[64] = {7};
  for (int i = 0; i < 10; ++i) writer.write(ch, i, i, i, payload, sizeof payload);
  EXPECT_EQ(writer.stats().chunks, 0u);
  writer.flush();
  EXPECT_EQ(writer.stats().chunks, 1u);
  EXPECT_EQ(fs::file_size(path + ".active"), writer.stats().file_bytes);
  EXPECT_EQ(mcap::read_file(path + ".active").messages, 10u);
  writer.flush();  // nothing open: no empty chunk
  EXPECT_EQ(writer.stats().chunks, 1u);

  writer.write(ch, 10, 10, 10, payload, sizeof payload);
  writer.flush_if_older(1'000'000'000, kMaxAgeNs);  // first sight of the chunk
  writer.flush_if_older(1'000'000'000 + kMaxAgeNs / 2, kMaxAgeNs);
  EXPECT_EQ(writer.stats().chunks, 1u);
  writer.flush_if_older(1'000'000'000 + kMaxAgeNs, kMaxAgeNs);
  EXPECT_EQ(writer.stats().chunks, 2u);
  writer.flush_if_older(2'000'000'000, kMaxAgeNs);  // nothing open
  EXPECT_EQ(writer.stats().chunks, 2u);
  EXPECT_EQ(mcap::read_file(path + ".active").messages, 11u);
  writer.close();
  EXPECT_TRUE(mcap::read_file(path).complete);
}

TEST(Mcap, LargeMessagesAndEmptyPayloads) {
  constexpr std::size_t kLarge = 3 << 20;  // bigger than a chunk
  TempDir dir("test_mcap");
  const std::string path = dir.file("large.mcap");
  std::mt19937 rng(kSeed);
  std::vector<std::uint8_t> big(kLarge);
  for (auto& byte : big) byte = static_cast<std::uint8_t>(rng());
  {
    mcap::Writer writer(path, {});
    const std::uint16_t ch = writer.add_channel(0, "big", "raw", {});
    writer.write(ch, 0, 5, 5, nullptr, 0);
    writer.write(ch, 1, 6, 6, big.data(), big.size());
    writer.write(ch, 2, 7, 7, nullptr, 0);
    writer.close();
  }
  const ReadBack r = read_all(path);
  EXPECT_TRUE(r.info.complete) << r.info.error;
  ASSERT_EQ(r.messages.size(), 3u);
  EXPECT_TRUE(r.messages[0].data.empty());
  EXPECT_EQ(r.messages[1].data, big);
  EXPECT_TRUE(r.messages[2].data.empty());
}

TEST(Mcap, WriterRejectsMisuseWithOneLineErrors) {
  TempDir dir("test_mcap");
  const std::string missing_dir = dir.file("no/such/dir/x.mcap");
  const std::string e = error_of([&] { mcap::Writer w(missing_dir, {}); });
  EXPECT_NE(e.find(missing_dir), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
  mcap::Writer writer(dir.file("misuse.mcap"), {});
  const std::uint8_t payload[1] = {0};
  EXPECT_NE(error_of([&] { writer.write(42, 0, 0, 0, payload, 1); }).find("unknown channel"), std::string::npos);
  EXPECT_NE(error_of([&] { writer.add_channel(9, "t", "raw", {}); }).find("unknown schema"), std::string::npos);
  const std::uint16_t s = writer.add_schema("s", "x", "");
  EXPECT_NE(error_of([&] { writer.add_schema(mcap::Schema{s, "dup", "", ""}); }).find("in use"), std::string::npos);
  const std::uint16_t c = writer.add_channel(s, "t", "raw", {});
  EXPECT_EQ(c, 1u);
  EXPECT_EQ(writer.add_channel(s, "u", "raw", {}), 2u);
  writer.close();
  EXPECT_TRUE(mcap::read_file(dir.file("misuse.mcap")).complete);
}

TEST(Mcap, NonMcapInputIsRefusedWithOneLineErrors) {
  constexpr std::size_t kRandomBytes = 4096;
  TempDir dir("test_mcap");
  std::mt19937 rng(kSeed);
  std::vector<std::uint8_t> noise(kRandomBytes);
  for (auto& byte : noise) byte = static_cast<std::uint8_t>(rng());
  noise[0] = 'x';
  spit(dir.file("noise.bin"), noise, noise.size());
  spit(dir.file("empty.mcap"), noise, 0);
  std::vector<std::uint8_t> magic_then_noise(kMagic, kMagic + 8);
  magic_then_noise.insert(magic_then_noise.end(), {0x05, 1, 0, 0, 0, 0, 0, 0, 0, 0});
  spit(dir.file("noheader.mcap"), magic_then_noise, magic_then_noise.size());
  for (const std::string name : {"noise.bin", "empty.mcap", "missing.mcap", "noheader.mcap"}) {
    const std::string path = dir.file(name);
    const std::string e = error_of([&] { mcap::read_file(path); });
    EXPECT_NE(e, "") << name;
    EXPECT_NE(e.find(path), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    const std::string out = dir.file(name + ".out");
    EXPECT_THROW(mcap::recover(path, out), mcap::McapError) << name;
    EXPECT_FALSE(fs::exists(out)) << name;
    EXPECT_FALSE(fs::exists(out + ".recover")) << name;
  }
  EXPECT_THROW(mcap::read_file(dir.file("")), mcap::McapError);  // a directory
}
