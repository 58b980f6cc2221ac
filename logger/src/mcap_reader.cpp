// MCAP reader: a sequential scan of the data section that checks every CRC, decompresses chunks
// with reused contexts, cross-checks Message Index records against the chunk they follow, and
// then checks the summary section (CRC, Statistics, Chunk Index, Summary Offset) against what
// the scan saw. recover() copies what the scan could read into a new writer.
#include <lz4frame.h>
#include <sys/stat.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "mcap_internal.hpp"
#include "trep/logger/mcap.hpp"

namespace trep::mcap {

namespace detail {

namespace {

// Decompressed chunks larger than this are taken for corruption rather than allocated.
constexpr std::uint64_t kMaxUncompressedChunk = std::uint64_t{4} << 30;
// The summary section (everything after DataEnd) is read into memory; larger ones are refused.
constexpr std::uint64_t kMaxSummaryBytes = std::uint64_t{1} << 30;
constexpr std::size_t kReadBufferBytes = 1 << 18;

std::uint32_t crc_of(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
  return static_cast<std::uint32_t>(crc32_z(crc, p, n));
}

// Bounds-checked little-endian reads over a byte range; any overrun clears ok.
struct Cursor {
  const std::uint8_t* p;
  std::size_t n;
  bool ok = true;

  Cursor(const std::uint8_t* data, std::size_t size) : p(data), n(size) {}
  bool take(std::size_t k) {
    if (!ok || k > n) {
      ok = false;
      return false;
    }
    return true;
  }
  std::uint8_t u8() {
    if (!take(1)) return 0;
    std::uint8_t v = p[0];
    p += 1;
    n -= 1;
    return v;
  }
  std::uint16_t u16() {
    if (!take(2)) return 0;
    std::uint16_t v = load_u16(p);
    p += 2;
    n -= 2;
    return v;
  }
  std::uint32_t u32() {
    if (!take(4)) return 0;
    std::uint32_t v = load_u32(p);
    p += 4;
    n -= 4;
    return v;
  }
  std::uint64_t u64() {
    if (!take(8)) return 0;
    std::uint64_t v = load_u64(p);
    p += 8;
    n -= 8;
    return v;
  }
  const std::uint8_t* bytes(std::uint64_t k) {
    if (k > n) {
      ok = false;
      return nullptr;
    }
    const std::uint8_t* at = p;
    p += k;
    n -= static_cast<std::size_t>(k);
    return at;
  }
  std::string str() {
    std::uint32_t len = u32();
    const std::uint8_t* at = ok ? bytes(len) : nullptr;
    return at != nullptr ? std::string(reinterpret_cast<const char*>(at), len) : std::string();
  }
  std::map<std::string, std::string> str_map() {
    std::map<std::string, std::string> m;
    std::uint32_t len = u32();
    const std::uint8_t* at = ok ? bytes(len) : nullptr;
    if (at == nullptr) return m;
    Cursor c(at, len);
    while (c.ok && c.n != 0) {
      std::string k = c.str();
      std::string v = c.str();
      if (c.ok) m.emplace(std::move(k), std::move(v));
    }
    ok = c.ok;
    return m;
  }
};

bool parse_schema(Cursor& c, Schema& s) {
  s.id = c.u16();
  s.name = c.str();
  s.encoding = c.str();
  s.data = c.str();
  return c.ok;
}

bool parse_channel(Cursor& c, Channel& ch) {
  ch.id = c.u16();
  ch.schema_id = c.u16();
  ch.topic = c.str();
  ch.message_encoding = c.str();
  ch.metadata = c.str_map();
  return c.ok;
}

bool same(const Schema& a, const Schema& b) {
  return a.id == b.id && a.name == b.name && a.encoding == b.encoding && a.data == b.data;
}
bool same(const Channel& a, const Channel& b) {
  return a.id == b.id && a.schema_id == b.schema_id && a.topic == b.topic && a.message_encoding == b.message_encoding &&
         a.metadata == b.metadata;
}

}  // namespace

struct ScanHooks {
  std::function<void(const std::string& profile, const std::string& library)> on_header;
  std::function<void(const Schema&)> on_schema;    // once per schema id, in file order
  std::function<void(const Channel&)> on_channel;  // once per channel id, in file order
  std::function<void(const Channel&, const Message&)> on_message;
  std::function<void(const std::string& name, const std::map<std::string, std::string>&)> on_metadata;
};

struct ScanResult {
  FileInfo info;
  bool data_end_seen = false;
  std::uint64_t corrupt_chunk_bytes = 0;
};

class Scanner {
 public:
  Scanner(const std::string& path, const ScanHooks& hooks) : path_(path), hooks_(hooks) {}

  ~Scanner() {
    if (file_ != nullptr) std::fclose(file_);
    if (zstd_ != nullptr) ZSTD_freeDCtx(zstd_);
    if (lz4_ != nullptr) LZ4F_freeDecompressionContext(lz4_);
  }

  ScanResult run() {
    open();
    FileInfo& info = result_.info;
    info.file_bytes = size_;
    std::uint8_t magic[kMagicSize];
    const std::size_t head = static_cast<std::size_t>(std::min<std::uint64_t>(size_, kMagicSize));
    if (!read_data(magic, head) || std::memcmp(magic, kMagic, head) != 0)
      throw McapError("mcap: '" + path_ + "' is not an MCAP file (bad magic)");
    if (head < kMagicSize) return truncated("in the leading magic");
    info.valid_bytes = pos_;
    scan_data_section();
    if (result_.data_end_seen) scan_summary();
    info.complete = info.error.empty();
    for (const auto& [id, s] : schemas_) info.schemas.push_back(s);
    for (const Channel* c : channel_order_) info.channels.push_back(*c);
    std::sort(info.channels.begin(), info.channels.end(),
              [](const Channel& a, const Channel& b) { return a.id < b.id; });
    return std::move(result_);
  }

 private:
  struct ChunkSeen {
    std::uint64_t offset, length, start, end, compressed_size, uncompressed_size;
    std::string compression;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> message_index_offsets;
    std::uint64_t message_index_length = 0;
  };
  struct IndexedMessage {
    std::uint64_t offset, log_time;
    std::uint16_t channel;
  };

  void open() {
    file_ = std::fopen(path_.c_str(), "rb");
    if (file_ == nullptr) throw McapError("mcap: cannot open '" + path_ + "': " + std::strerror(errno));
    struct stat st {};
    if (fstat(fileno(file_), &st) != 0) throw McapError("mcap: cannot stat '" + path_ + "': " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) throw McapError("mcap: '" + path_ + "' is not a regular file");
    size_ = static_cast<std::uint64_t>(st.st_size);
    if (size_ == 0) throw McapError("mcap: '" + path_ + "' is not an MCAP file (empty)");
    std::setvbuf(file_, nullptr, _IOFBF, kReadBufferBytes);
  }

  // Reads the next n bytes; data-section bytes feed the DataEnd CRC.
  bool read_data(std::uint8_t* dst, std::size_t n) {
    if (n == 0) return true;
    if (size_ - pos_ < n || std::fread(dst, 1, n, file_) != n) return false;
    data_crc_ = crc_of(dst, n, data_crc_);
    pos_ += n;
    return true;
  }

  void note(const std::string& what) {
    if (result_.info.error.empty()) result_.info.error = "mcap: '" + path_ + "': " + what;
  }
  ScanResult truncated(const std::string& where) {
    note("truncated " + where + " (" + std::to_string(result_.info.valid_bytes) + " of " + std::to_string(size_) +
         " bytes readable)");
    result_.info.complete = false;
    return std::move(result_);
  }
  std::string at(std::uint64_t offset) const { return " at offset " + std::to_string(offset); }

  // Record prefix and content; false (with the error noted) when the file ends inside it.
  bool read_record(std::uint8_t& opcode, ByteBuffer& content, std::uint64_t& start) {
    start = pos_;
    std::uint8_t prefix[kRecordPrefix];
    if (pos_ == size_) {
      note("ends" + at(pos_) + " before the DataEnd record (truncated)");
      return false;
    }
    if (!read_data(prefix, kRecordPrefix)) {
      note("truncated in a record header" + at(start));
      return false;
    }
    opcode = prefix[0];
    const std::uint64_t len = load_u64(prefix + 1);
    if (len > size_ - pos_) {
      note("truncated in a record (opcode 0x" + hex(opcode) + ", " + std::to_string(len) + " bytes)" + at(start));
      return false;
    }
    content.resize(static_cast<std::size_t>(len));
    if (!read_data(content.data(), content.size())) {
      note("read error" + at(start));
      return false;
    }
    return true;
  }

  static std::string hex(std::uint8_t v) {
    char buf[3];
    std::snprintf(buf, sizeof buf, "%02x", v);
    return buf;
  }

  void scan_data_section() {
    FileInfo& info = result_.info;
    // The first record must be the Header.
    std::uint8_t prefix[kRecordPrefix];
    const std::size_t avail = static_cast<std::size_t>(std::min<std::uint64_t>(kRecordPrefix, size_ - pos_));
    if (avail == 0 || !read_data(prefix, avail)) {
      note("truncated in the Header record");
      return;
    }
    if (prefix[0] != op::Header)
      throw McapError("mcap: '" + path_ + "' is not an MCAP file (no Header record after the magic)");
    if (avail < kRecordPrefix || load_u64(prefix + 1) > size_ - pos_) {
      note("truncated in the Header record");
      return;
    }
    record_.resize(static_cast<std::size_t>(load_u64(prefix + 1)));
    if (!read_data(record_.data(), record_.size())) {
      note("read error in the Header record");
      return;
    }
    {
      Cursor c(record_.data(), record_.size());
      info.profile = c.str();
      info.library = c.str();
      if (!c.ok) {
        note("malformed Header record");
        return;
      }
      if (hooks_.on_header) hooks_.on_header(info.profile, info.library);
    }
    info.valid_bytes = pos_;

    std::uint8_t opcode = 0;
    std::uint64_t start = 0;
    for (;;) {
      const std::uint32_t crc_before = data_crc_;
      if (!read_record(opcode, record_, start)) return;
      if (opcode != op::MessageIndex) end_message_index_run();
      switch (opcode) {
        case op::DataEnd: {
          Cursor c(record_.data(), record_.size());
          const std::uint32_t crc = c.u32();
          if (!c.ok) {
            note("malformed DataEnd record" + at(start));
          } else if (crc != 0 && crc != crc_before) {
            note("data section CRC mismatch (DataEnd says " + std::to_string(crc) + ", data gives " +
                 std::to_string(crc_before) + ")");
          }
          result_.data_end_seen = true;
          data_end_end_ = pos_;
          info.valid_bytes = pos_;
          return;
        }
        case op::Chunk:
          handle_chunk(start);
          break;
        case op::MessageIndex:
          handle_message_index(start);
          break;
        case op::Schema:
        case op::Channel:
        case op::Message: {
          Cursor c(record_.data(), record_.size());
          handle_inner(opcode, c, start, false);
          break;
        }
        case op::Metadata: {
          Cursor c(record_.data(), record_.size());
          std::string name = c.str();
          std::map<std::string, std::string> metadata = c.str_map();
          if (!c.ok) {
            note("malformed Metadata record" + at(start));
            break;
          }
          if (hooks_.on_metadata) hooks_.on_metadata(name, metadata);
          info.metadata.emplace_back(std::move(name), std::move(metadata));
          break;
        }
        case op::Attachment:
          break;  // not used here; its CRC is not checked
        case op::Header:
        case op::Footer:
        case 0x00:
          note("unexpected record (opcode 0x" + hex(opcode) + ") in the data section" + at(start) + "; scan stopped");
          return;
        default:
          break;  // unknown records are skipped, as the spec asks
      }
      info.valid_bytes = pos_;
    }
  }

  // Schema, Channel and Message records, at top level or inside a chunk.
  void handle_inner(std::uint8_t opcode, Cursor& c, std::uint64_t where, bool in_chunk) {
    switch (opcode) {
      case op::Schema: {
        Schema s;
        if (!parse_schema(c, s)) return note("malformed Schema record" + at(where));
        add_schema(s, where);
        return;
      }
      case op::Channel: {
        Channel ch;
        if (!parse_channel(c, ch)) return note("malformed Channel record" + at(where));
        add_channel(ch, where);
        return;
      }
      case op::Message: {
        message_.channel_id = c.u16();
        message_.sequence = c.u32();
        message_.log_time_ns = c.u64();
        message_.publish_time_ns = c.u64();
        if (!c.ok) return note("malformed Message record" + at(where));
        const Channel* ch = channels_[message_.channel_id].get();
        if (ch == nullptr) return note("message on unknown channel " + std::to_string(message_.channel_id) + at(where));
        if (in_chunk) chunk_messages_.push_back({where, message_.log_time_ns, message_.channel_id});
        FileInfo& info = result_.info;
        if (info.messages == 0) {
          info.start_time_ns = info.end_time_ns = message_.log_time_ns;
        } else {
          info.start_time_ns = std::min(info.start_time_ns, message_.log_time_ns);
          info.end_time_ns = std::max(info.end_time_ns, message_.log_time_ns);
        }
        ++info.messages;
        ++info.message_count[message_.channel_id];
        if (hooks_.on_message) {
          message_.data.assign(c.p, c.p + c.n);
          hooks_.on_message(*ch, message_);
        }
        return;
      }
      default:
        return;
    }
  }

  void add_schema(const Schema& s, std::uint64_t where) {
    if (s.id == 0) return;  // invalid; readers ignore it
    auto it = schemas_.find(s.id);
    if (it != schemas_.end()) {
      if (!same(it->second, s)) note("Schema " + std::to_string(s.id) + " redefined differently" + at(where));
      return;
    }
    schemas_.emplace(s.id, s);
    if (hooks_.on_schema) hooks_.on_schema(s);
  }

  void add_channel(const Channel& ch, std::uint64_t where) {
    std::unique_ptr<Channel>& slot = channels_[ch.id];
    if (slot) {
      if (!same(*slot, ch)) note("Channel " + std::to_string(ch.id) + " redefined differently" + at(where));
      return;
    }
    if (ch.schema_id != 0 && schemas_.count(ch.schema_id) == 0)
      note("Channel " + std::to_string(ch.id) + " refers to schema " + std::to_string(ch.schema_id) +
           " before it is defined" + at(where));
    slot = std::make_unique<Channel>(ch);
    channel_order_.push_back(slot.get());
    if (hooks_.on_channel) hooks_.on_channel(ch);
  }

  // Decompresses `src` into unzipped_; an empty string on success, else what went wrong.
  std::string decompress(const std::string& compression, const std::uint8_t* src, std::size_t n,
                         std::uint64_t uncompressed_size) {
    if (uncompressed_size > kMaxUncompressedChunk) return "implausible uncompressed_size";
    if (compression == "zstd") {
      const unsigned long long content = ZSTD_getFrameContentSize(src, n);
      if (content == ZSTD_CONTENTSIZE_ERROR) return "not a zstd frame";
      if (content != ZSTD_CONTENTSIZE_UNKNOWN && content != uncompressed_size)
        return "zstd frame size differs from uncompressed_size";
      if (zstd_ == nullptr && (zstd_ = ZSTD_createDCtx()) == nullptr) return "cannot create a zstd context";
      unzipped_.resize(static_cast<std::size_t>(uncompressed_size));
      const std::size_t r = ZSTD_decompressDCtx(zstd_, unzipped_.data(), unzipped_.size(), src, n);
      if (ZSTD_isError(r)) return std::string("zstd: ") + ZSTD_getErrorName(r);
      if (r != uncompressed_size) return "decompressed size differs from uncompressed_size";
      return {};
    }
    if (compression == "lz4") {
      if (lz4_ == nullptr && LZ4F_isError(LZ4F_createDecompressionContext(&lz4_, LZ4F_VERSION)))
        return "cannot create an lz4 context";
      LZ4F_resetDecompressionContext(lz4_);
      unzipped_.resize(static_cast<std::size_t>(uncompressed_size));
      std::size_t in_at = 0, out_at = 0;
      for (;;) {
        std::size_t in_n = n - in_at, out_n = unzipped_.size() - out_at;
        const std::size_t hint = LZ4F_decompress(lz4_, unzipped_.data() + out_at, &out_n, src + in_at, &in_n, nullptr);
        if (LZ4F_isError(hint)) return std::string("lz4: ") + LZ4F_getErrorName(hint);
        in_at += in_n;
        out_at += out_n;
        if (hint == 0) {
          if (in_at != n) return "data after the lz4 frame";
          break;
        }
        if (in_n == 0 && out_n == 0) return "lz4 frame incomplete or larger than uncompressed_size";
      }
      if (out_at != uncompressed_size) return "decompressed size differs from uncompressed_size";
      return {};
    }
    return "unsupported compression '" + compression + "'";
  }

  void handle_chunk(std::uint64_t where) {
    FileInfo& info = result_.info;
    Cursor c(record_.data(), record_.size());
    ChunkSeen seen;
    seen.offset = where;
    seen.length = kRecordPrefix + record_.size();
    seen.start = c.u64();
    seen.end = c.u64();
    seen.uncompressed_size = c.u64();
    const std::uint32_t crc = c.u32();
    seen.compression = c.str();
    seen.compressed_size = c.u64();
    const std::uint8_t* records = c.ok ? c.bytes(seen.compressed_size) : nullptr;
    last_chunk_ok_ = false;
    auto corrupt = [&](const std::string& why) {
      ++info.corrupt_chunks;
      result_.corrupt_chunk_bytes += seen.length;
      note("corrupt chunk" + at(where) + ": " + why + "; chunk skipped");
    };
    if (records == nullptr) return corrupt("malformed Chunk record");
    const std::uint8_t* data = records;
    if (!seen.compression.empty()) {
      std::string why =
          decompress(seen.compression, records, static_cast<std::size_t>(seen.compressed_size), seen.uncompressed_size);
      if (!why.empty()) return corrupt(why);
      data = unzipped_.data();
    } else if (seen.compressed_size != seen.uncompressed_size) {
      return corrupt("uncompressed chunk with records size different from uncompressed_size");
    }
    const std::size_t n = static_cast<std::size_t>(seen.uncompressed_size);
    if (crc != 0) {
      const std::uint32_t actual = crc_of(data, n);
      if (actual != crc)
        return corrupt("CRC mismatch (records give " + std::to_string(actual) + ", chunk says " + std::to_string(crc) +
                       ")");
    }
    // Check the framing of the records before delivering any of them.
    for (Cursor r(data, n); r.n != 0;) {
      r.u8();
      const std::uint64_t len = r.u64();
      if (!r.ok || r.bytes(len) == nullptr) return corrupt("records do not parse");
    }
    chunk_messages_.clear();
    const std::uint64_t messages_before = info.messages;
    std::uint64_t lo = ~std::uint64_t{0}, hi = 0;
    for (Cursor r(data, n); r.n != 0;) {
      const std::uint64_t inner = static_cast<std::uint64_t>(r.p - data);
      const std::uint8_t opcode = r.u8();
      const std::uint64_t len = r.u64();
      Cursor body(r.bytes(len), static_cast<std::size_t>(len));
      handle_inner(opcode, body, inner, true);
    }
    for (const IndexedMessage& m : chunk_messages_) {
      lo = std::min(lo, m.log_time);
      hi = std::max(hi, m.log_time);
    }
    if (info.messages != messages_before && (lo != seen.start || hi != seen.end))
      note("chunk" + at(where) + " message_start_time/message_end_time do not match its messages");
    if (info.messages == messages_before && (seen.start != 0 || seen.end != 0))
      note("chunk" + at(where) + " without messages has non-zero times");
    ++info.chunks;
    if (info.chunks == 1)
      info.compression = seen.compression;
    else if (info.compression != seen.compression)
      info.compression = "mixed";
    chunks_.push_back(std::move(seen));
    last_chunk_ok_ = true;
    index_run_channels_.clear();
    index_run_active_ = true;
    // Messages per channel in this chunk, for the Message Index checks.
    chunk_channel_counts_.clear();
    for (const IndexedMessage& m : chunk_messages_) ++chunk_channel_counts_[m.channel];
  }

  void handle_message_index(std::uint64_t where) {
    if (!index_run_active_) {
      if (last_chunk_ok_ || chunks_.empty()) note("Message Index record not right after a chunk" + at(where));
      return;  // follows a skipped chunk (or nothing): nothing to check against
    }
    Cursor c(record_.data(), record_.size());
    const std::uint16_t channel = c.u16();
    const std::uint32_t bytes = c.u32();
    const std::uint8_t* entries = c.ok ? c.bytes(bytes) : nullptr;
    if (entries == nullptr || bytes % 16 != 0) return note("malformed Message Index record" + at(where));
    if (!index_run_channels_.insert(channel).second)
      return note("two Message Index records for channel " + std::to_string(channel) + at(where));
    ChunkSeen& chunk = chunks_.back();
    chunk.message_index_offsets.emplace_back(channel, where);
    chunk.message_index_length = pos_ - (chunk.offset + chunk.length);
    const std::size_t count = bytes / 16;
    auto expected = chunk_channel_counts_.find(channel);
    if (count == 0) return;
    if (expected == chunk_channel_counts_.end() || expected->second != count)
      return note("Message Index for channel " + std::to_string(channel) + at(where) +
                  " does not list the chunk's messages of that channel");
    for (std::size_t i = 0; i < count; ++i) {
      const std::uint64_t log_time = load_u64(entries + 16 * i), offset = load_u64(entries + 16 * i + 8);
      auto it = std::lower_bound(chunk_messages_.begin(), chunk_messages_.end(), offset,
                                 [](const IndexedMessage& m, std::uint64_t o) { return m.offset < o; });
      if (it == chunk_messages_.end() || it->offset != offset || it->channel != channel || it->log_time != log_time)
        return note("Message Index for channel " + std::to_string(channel) + at(where) +
                    " points at no matching message (offset " + std::to_string(offset) + ")");
    }
  }

  // After the Message Index records of a chunk: if there are any, every channel must have one.
  void end_message_index_run() {
    if (!index_run_active_) return;
    index_run_active_ = false;
    if (index_run_channels_.empty()) return;
    for (const auto& [channel, count] : chunk_channel_counts_)
      if (index_run_channels_.count(channel) == 0)
        note("chunk" + at(chunks_.back().offset) + " has no Message Index for channel " + std::to_string(channel));
  }

  // Everything after DataEnd: summary, summary offsets, footer, magic.
  void scan_summary() {
    FileInfo& info = result_.info;
    const std::uint64_t rest = size_ - pos_;
    const std::uint64_t tail_min = kRecordPrefix + kFooterContent + kMagicSize;
    if (rest < tail_min) {
      note("truncated after the DataEnd record (no footer)");
      return;
    }
    if (rest > kMaxSummaryBytes) {
      note("summary section too large (" + std::to_string(rest) + " bytes)");
      return;
    }
    ByteBuffer& tail = record_;
    tail.resize(static_cast<std::size_t>(rest));
    if (std::fread(tail.data(), 1, tail.size(), file_) != tail.size()) {
      note("read error in the summary section");
      return;
    }
    const std::size_t footer_at = tail.size() - kMagicSize - kRecordPrefix - kFooterContent;
    const std::uint8_t* footer = tail.data() + footer_at;
    if (std::memcmp(tail.data() + tail.size() - kMagicSize, kMagic, kMagicSize) != 0 || footer[0] != op::Footer ||
        load_u64(footer + 1) != kFooterContent) {
      note("no Footer and trailing magic at the end (truncated or corrupt)");
      return;
    }
    const std::uint64_t summary_start = load_u64(footer + 9);
    info.has_summary = summary_start != 0;
    const std::uint64_t summary_offset_start = load_u64(footer + 17);
    const std::uint32_t summary_crc = load_u32(footer + 25);
    const std::uint64_t base = data_end_end_;
    const std::uint64_t footer_offset = base + footer_at;
    if (summary_crc != 0) {
      const std::uint32_t actual = crc_of(tail.data(), footer_at + kRecordPrefix + 16);
      if (actual != summary_crc) {
        note("summary CRC mismatch (footer says " + std::to_string(summary_crc) + ", summary gives " +
             std::to_string(actual) + ")");
        return;
      }
    }
    if (summary_start == 0) {
      if (footer_at != 0) note("records between DataEnd and Footer but summary_start is 0");
      info.valid_bytes = size_;
      return;
    }
    if (summary_start != base) {
      note("Footer summary_start " + std::to_string(summary_start) + " is not the end of DataEnd (" +
           std::to_string(base) + ")");
      return;
    }
    if (summary_offset_start != 0 && (summary_offset_start < base || summary_offset_start > footer_offset)) {
      note("Footer summary_offset_start out of range");
      return;
    }

    struct GroupSeen {
      std::uint64_t start, length;
    };
    std::map<std::uint8_t, GroupSeen> groups;
    std::vector<std::pair<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>> offsets;  // SummaryOffset records
    std::uint8_t previous = 0;
    std::size_t chunk_index_at = 0;
    std::optional<std::uint64_t> stat_messages, stat_start, stat_end;
    std::uint32_t stat_chunks = 0, stat_channels = 0;
    std::uint16_t stat_schemas = 0;
    std::map<std::uint16_t, std::uint64_t> stat_counts;
    bool statistics = false;
    for (Cursor r(tail.data(), footer_at); r.n != 0;) {
      const std::uint64_t where = base + static_cast<std::uint64_t>(r.p - tail.data());
      const std::uint8_t opcode = r.u8();
      const std::uint64_t len = r.u64();
      const std::uint8_t* body = r.ok ? r.bytes(len) : nullptr;
      if (body == nullptr) return note("summary section records do not parse" + at(where));
      Cursor c(body, static_cast<std::size_t>(len));
      const bool in_offsets = summary_offset_start != 0 && where >= summary_offset_start;
      if (in_offsets != (opcode == op::SummaryOffset))
        return note("record 0x" + hex(opcode) + at(where) + " on the wrong side of summary_offset_start");
      if (opcode != previous) {
        if (groups.count(opcode) != 0) return note("summary records not grouped by opcode" + at(where));
        groups[opcode] = {where, 0};
        previous = opcode;
      }
      groups[opcode].length += kRecordPrefix + len;
      switch (opcode) {
        case op::Schema: {
          Schema s;
          if (!parse_schema(c, s)) return note("malformed summary Schema" + at(where));
          add_schema(s, where);
          break;
        }
        case op::Channel: {
          Channel ch;
          if (!parse_channel(c, ch)) return note("malformed summary Channel" + at(where));
          add_channel(ch, where);
          break;
        }
        case op::Statistics: {
          info.has_statistics = true;
          if (statistics) return note("more than one Statistics record");
          statistics = true;
          stat_messages = c.u64();
          stat_schemas = c.u16();
          stat_channels = c.u32();
          c.u32();  // attachment_count
          c.u32();  // metadata_count
          stat_chunks = c.u32();
          stat_start = c.u64();
          stat_end = c.u64();
          const std::uint32_t bytes = c.u32();
          const std::uint8_t* m = c.ok ? c.bytes(bytes) : nullptr;
          if (m == nullptr || bytes % 10 != 0) return note("malformed Statistics record");
          for (std::uint32_t i = 0; i < bytes; i += 10) stat_counts[load_u16(m + i)] = load_u64(m + i + 2);
          break;
        }
        case op::ChunkIndex: {
          info.has_chunk_index = true;
          if (chunk_index_at >= chunks_.size()) return note("more Chunk Index records than chunks" + at(where));
          const ChunkSeen& k = chunks_[chunk_index_at++];
          const std::uint64_t start = c.u64(), end = c.u64(), offset = c.u64(), length = c.u64();
          const std::uint32_t bytes = c.u32();
          const std::uint8_t* m = c.ok ? c.bytes(bytes) : nullptr;
          const std::uint64_t index_length = c.u64();
          const std::string compression = c.str();
          const std::uint64_t compressed = c.u64(), uncompressed = c.u64();
          if (!c.ok || m == nullptr || bytes % 10 != 0) return note("malformed Chunk Index record" + at(where));
          std::vector<std::pair<std::uint16_t, std::uint64_t>> index_offsets;
          for (std::uint32_t i = 0; i < bytes; i += 10)
            index_offsets.emplace_back(load_u16(m + i), load_u64(m + i + 2));
          auto sorted = k.message_index_offsets;
          std::sort(sorted.begin(), sorted.end());
          std::sort(index_offsets.begin(), index_offsets.end());
          if (start != k.start || end != k.end || offset != k.offset || length != k.length ||
              compression != k.compression || compressed != k.compressed_size || uncompressed != k.uncompressed_size ||
              index_offsets != sorted || index_length != k.message_index_length)
            return note("Chunk Index" + at(where) + " does not match the chunk" + this->at(k.offset));
          break;
        }
        case op::SummaryOffset: {
          const std::uint8_t group = c.u8();
          const std::uint64_t start = c.u64(), length = c.u64();
          if (!c.ok) return note("malformed Summary Offset record" + at(where));
          offsets.push_back({group, {start, length}});
          break;
        }
        case op::AttachmentIndex:
        case op::MetadataIndex:
          break;
        case op::Header:
        case op::Footer:
        case op::Message:
        case op::Chunk:
        case op::MessageIndex:
        case op::Attachment:
        case op::Metadata:
        case op::DataEnd:
        case 0x00:
          return note("record 0x" + hex(opcode) + " not allowed in the summary section" + at(where));
        default:
          break;
      }
    }
    for (const auto& [group, range] : offsets) {
      auto it = groups.find(group);
      if (it == groups.end() || it->second.start != range.first || it->second.length != range.second)
        return note("Summary Offset for opcode 0x" + hex(group) + " does not match the summary section");
    }
    if (chunk_index_at != 0 && chunk_index_at != chunks_.size())
      return note("summary has " + std::to_string(chunk_index_at) + " Chunk Index records for " +
                  std::to_string(chunks_.size()) + " chunks");
    if (statistics) {
      std::set<std::uint16_t> channel_ids;
      for (const Channel* ch : channel_order_) channel_ids.insert(ch->id);
      if (*stat_messages != info.messages || stat_chunks != chunks_.size() || stat_schemas != schemas_.size() ||
          stat_channels != channel_ids.size() ||
          (info.messages != 0 && (*stat_start != info.start_time_ns || *stat_end != info.end_time_ns)))
        return note("Statistics record does not match the data section");
      if (!stat_counts.empty() && stat_counts != info.message_count)
        return note("Statistics channel_message_counts do not match the data section");
    }
    info.valid_bytes = size_;
  }

  std::string path_;
  const ScanHooks& hooks_;
  std::FILE* file_ = nullptr;
  std::uint64_t size_ = 0, pos_ = 0, data_end_end_ = 0;
  std::uint32_t data_crc_ = 0;
  ScanResult result_;
  ByteBuffer record_, unzipped_;
  ZSTD_DCtx* zstd_ = nullptr;
  LZ4F_dctx* lz4_ = nullptr;
  std::map<std::uint16_t, Schema> schemas_;
  std::vector<std::unique_ptr<Channel>> channels_ = std::vector<std::unique_ptr<Channel>>(1 << 16);
  std::vector<const Channel*> channel_order_;
  Message message_;
  std::vector<ChunkSeen> chunks_;
  std::vector<IndexedMessage> chunk_messages_;  // of the last good chunk, in offset order
  std::map<std::uint16_t, std::uint64_t> chunk_channel_counts_;
  std::set<std::uint16_t> index_run_channels_;
  bool index_run_active_ = false, last_chunk_ok_ = false;
};

}  // namespace detail

FileInfo read_file(const std::string& path, const std::function<void(const Channel&, const Message&)>& on_message) {
  detail::ScanHooks hooks;
  hooks.on_message = on_message;
  return detail::Scanner(path, hooks).run().info;
}

FileInfo read_file(const std::string& path, const std::function<void(const Schema&)>& on_schema,
                   const std::function<void(const Channel&, const Message&)>& on_message) {
  detail::ScanHooks hooks;
  hooks.on_schema = on_schema;
  hooks.on_message = on_message;
  return detail::Scanner(path, hooks).run().info;
}

RecoverReport recover(const std::string& in, const std::string& out, const WriterOptions& options) {
  std::unique_ptr<Writer> writer;
  std::set<std::uint16_t> schemas, channels;
  WriterOptions opt = options;
  auto ensure_writer = [&] {
    if (!writer) writer = std::make_unique<Writer>(out, opt, out + ".recover");
  };
  detail::ScanHooks hooks;
  hooks.on_header = [&](const std::string& profile, const std::string&) {
    if (opt.profile.empty()) opt.profile = profile;
    ensure_writer();
  };
  hooks.on_schema = [&](const Schema& s) {
    ensure_writer();
    writer->add_schema(s);
    schemas.insert(s.id);
  };
  hooks.on_channel = [&](const Channel& c) {
    ensure_writer();
    if (c.schema_id != 0 && schemas.count(c.schema_id) == 0) return;  // unusable: its schema is unknown
    writer->add_channel(c);
    channels.insert(c.id);
  };
  hooks.on_metadata = [&](const std::string& name, const std::map<std::string, std::string>& metadata) {
    ensure_writer();
    writer->add_metadata(name, metadata);
  };
  hooks.on_message = [&](const Channel& c, const Message& m) {
    if (channels.count(c.id) == 0) return;
    writer->write(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data.data(), m.data.size());
  };
  detail::ScanResult scan;
  try {
    scan = detail::Scanner(in, hooks).run();
    ensure_writer();
    writer->close();
  } catch (...) {
    if (writer) writer->discard();
    throw;
  }
  RecoverReport report;
  report.messages = writer->stats().messages;
  report.chunks = scan.info.chunks;
  report.output_chunks = writer->stats().chunks;
  report.dropped_bytes = scan.corrupt_chunk_bytes;
  if (!scan.data_end_seen) report.dropped_bytes += scan.info.file_bytes - scan.info.valid_bytes;
  return report;
}

}  // namespace trep::mcap
