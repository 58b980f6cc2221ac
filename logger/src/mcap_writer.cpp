// MCAP writer: messages go into chunks (one reused buffer), each chunk is compressed with a reused
// zstd or lz4-frame context, written with its Message Index records, and indexed in the summary.
#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "mcap_internal.hpp"
#include "trep/logger/mcap.hpp"

namespace trep::mcap {

Compression parse_compression(const std::string& name) {
  if (name == "zstd") return Compression::Zstd;
  if (name == "lz4") return Compression::Lz4;
  if (name == "none" || name.empty()) return Compression::None;
  throw std::invalid_argument("unknown compression '" + name + "' (expected zstd, lz4 or none)");
}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::Zstd:
      return "zstd";
    case Compression::Lz4:
      return "lz4";
    case Compression::None:
      break;
  }
  return "";
}

namespace detail {

namespace {

std::uint32_t crc_update(std::uint32_t crc, const std::uint8_t* p, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(crc, p, n));
}

void put_string_map(ByteBuffer& b, const std::map<std::string, std::string>& m) {
  std::size_t bytes = 0;
  for (const auto& [k, v] : m) bytes += 8 + k.size() + v.size();
  b.put_u32(static_cast<std::uint32_t>(bytes));
  for (const auto& [k, v] : m) {
    b.put_string(k);
    b.put_string(v);
  }
}

}  // namespace

void put_schema_record(ByteBuffer& b, const Schema& s) {
  std::size_t at = b.begin_record(op::Schema);
  b.put_u16(s.id);
  b.put_string(s.name);
  b.put_string(s.encoding);
  b.put_string(s.data);  // uint32 length-prefixed bytes
  b.end_record(at);
}

void put_channel_record(ByteBuffer& b, const Channel& c) {
  std::size_t at = b.begin_record(op::Channel);
  b.put_u16(c.id);
  b.put_u16(c.schema_id);
  b.put_string(c.topic);
  b.put_string(c.message_encoding);
  put_string_map(b, c.metadata);
  b.end_record(at);
}

class WriterImpl {
 public:
  WriterImpl(const std::string& path, const WriterOptions& options, const std::string& active_path)
      : final_path_(path), active_path_(active_path), opt_(options) {
    if (path.empty()) throw McapError("mcap: empty output path");
    try {
      switch (opt_.compression) {
        case Compression::Zstd:
          zctx_ = ZSTD_createCCtx();
          if (zctx_ == nullptr) fail("cannot create a zstd context");
          break;
        case Compression::Lz4:
          if (LZ4F_isError(LZ4F_createCompressionContext(&lctx_, LZ4F_VERSION))) fail("cannot create an lz4 context");
          break;
        case Compression::None:
          break;
      }
      chunk_.reserve(std::min<std::size_t>(opt_.chunk_size_bytes, std::size_t{64} << 20) + 4096);
      file_ = std::fopen(active_path_.c_str(), "wb");
      if (file_ == nullptr) fail_errno("cannot open for writing");
      open_ = true;
      scratch_.put_bytes(kMagic, kMagicSize);
      std::size_t at = scratch_.begin_record(op::Header);
      scratch_.put_string(opt_.profile);
      scratch_.put_string(opt_.library);
      scratch_.end_record(at);
      emit(scratch_.data(), scratch_.size(), true);
      // The file is never empty once the writer exists, so a crash leaves something recognisable.
      if (std::fflush(file_) != 0) fail_errno("write failed");
    } catch (...) {
      release();
      throw;
    }
  }

  ~WriterImpl() { release(); }

  // Stops without completing the file: closes it and deletes the active file.
  void discard() {
    if (!open_) return;
    open_ = false;
    std::fclose(file_);
    file_ = nullptr;
    std::remove(active_path_.c_str());
  }

  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
    check_usable();
    if (next_schema_id_ > std::numeric_limits<std::uint16_t>::max()) fail("too many schemas");
    Schema s{static_cast<std::uint16_t>(next_schema_id_), name, encoding, data};
    insert_schema(s);
    return s.id;
  }

  void add_schema(const Schema& s) {
    check_usable();
    if (s.id == 0) fail("schema id 0 is reserved");
    if (schemas_.count(s.id) != 0) fail("schema id " + std::to_string(s.id) + " already in use");
    insert_schema(s);
  }

  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& encoding,
                            const std::map<std::string, std::string>& metadata) {
    check_usable();
    if (next_channel_id_ > std::numeric_limits<std::uint16_t>::max()) fail("too many channels");
    Channel c{static_cast<std::uint16_t>(next_channel_id_), schema_id, topic, encoding, metadata};
    insert_channel(c);
    return c.id;
  }

  void add_channel(const Channel& c) {
    check_usable();
    if (c.id < channels_.size() && channels_[c.id].used) fail("channel id " + std::to_string(c.id) + " already in use");
    insert_channel(c);
  }

  // Metadata records live in the data section between chunks, indexed in the summary.
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& metadata) {
    check_usable();
    close_chunk();
    scratch_.clear();
    std::size_t at = scratch_.begin_record(op::Metadata);
    scratch_.put_string(name);
    put_string_map(scratch_, metadata);
    scratch_.end_record(at);
    metadata_index_.push_back({pos_, scratch_.size(), name});
    emit(scratch_.data(), scratch_.size(), true);
  }

  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
             const std::uint8_t* data, std::size_t size) {
    check_usable();
    if (channel_id >= channels_.size() || !channels_[channel_id].used)
      fail("write on unknown channel id " + std::to_string(channel_id));
    if (size != 0 && data == nullptr) fail("write with null data");
    // A message that would stretch the open chunk past its duration starts the next one.
    if (chunk_messages_ != 0) {
      std::uint64_t lo = std::min(chunk_start_, log_time), hi = std::max(chunk_end_, log_time);
      if (hi - lo > opt_.chunk_duration_ns) close_chunk();
    }
    const std::size_t offset = chunk_.size();
    std::uint8_t* p = chunk_.grow(kRecordPrefix + kMessageFixed + size);
    p[0] = op::Message;
    store_u64(p + 1, kMessageFixed + size);
    store_u16(p + 9, channel_id);
    store_u32(p + 11, sequence);
    store_u64(p + 15, log_time);
    store_u64(p + 23, publish_time);
    if (size != 0) std::memcpy(p + kRecordPrefix + kMessageFixed, data, size);

    ChannelState& ch = channels_[channel_id];
    if (ch.index.empty()) chunk_channels_.push_back(channel_id);
    ch.index.push_back({log_time, offset});
    ++ch.count;
    if (chunk_messages_ == 0) {
      chunk_start_ = chunk_end_ = log_time;
    } else {
      chunk_start_ = std::min(chunk_start_, log_time);
      chunk_end_ = std::max(chunk_end_, log_time);
    }
    ++chunk_messages_;
    if (stats_.messages == 0) {
      start_time_ = end_time_ = log_time;
    } else {
      start_time_ = std::min(start_time_, log_time);
      end_time_ = std::max(end_time_, log_time);
    }
    ++stats_.messages;
    stats_.uncompressed_bytes += kRecordPrefix + kMessageFixed + size;
    if (chunk_.size() >= opt_.chunk_size_bytes || chunk_end_ - chunk_start_ >= opt_.chunk_duration_ns) close_chunk();
  }

  void flush() {
    check_usable();
    close_chunk();
    if (std::fflush(file_) != 0) fail_errno("write failed");
  }

  void flush_if_older(std::uint64_t now_ns, std::uint64_t max_age_ns) {
    check_usable();
    if (chunk_messages_ == 0) return;
    if (!chunk_seen_) {
      chunk_seen_ = true;
      chunk_seen_at_ = now_ns;
    }
    if (now_ns >= chunk_seen_at_ && now_ns - chunk_seen_at_ >= max_age_ns) flush();
  }

  void close() {
    if (!open_) return;
    if (failed_) {
      // The file stays as `.active`: what reached it can be recovered.
      open_ = false;
      std::fclose(file_);
      file_ = nullptr;
      return;
    }
    try {
      close_chunk();
      write_tail();
    } catch (...) {
      failed_ = true;
      throw;
    }
    open_ = false;
    std::FILE* f = file_;
    file_ = nullptr;
    bool flushed = std::fflush(f) == 0;
    int err = errno;
    if (std::fclose(f) != 0 && flushed) {
      flushed = false;
      err = errno;
    }
    if (!flushed) {
      errno = err;
      fail_errno("write failed");
    }
    if (active_path_ != final_path_ && std::rename(active_path_.c_str(), final_path_.c_str()) != 0)
      fail_errno("cannot rename '" + active_path_ + "' to it");
  }

  bool is_open() const { return open_; }

  const Writer::Stats& stats() const {
    stats_.messages_per_channel.clear();
    for (std::size_t id = 0; id < channels_.size(); ++id)
      if (channels_[id].used) stats_.messages_per_channel[static_cast<std::uint16_t>(id)] = channels_[id].count;
    return stats_;
  }
  const std::string& final_path() const { return final_path_; }
  const std::string& active_path() const { return active_path_; }

 private:
  struct IndexEntry {
    std::uint64_t log_time, offset;
  };
  struct ChannelState {
    bool used = false;
    Channel channel;
    std::uint64_t count = 0;
    std::vector<IndexEntry> index;  // messages of this channel in the open chunk (capacity reused)
  };
  struct ChunkIndexEntry {
    std::uint64_t start, end, offset, length;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> message_index_offsets;
    std::uint64_t message_index_length, compressed_size, uncompressed_size;
    const char* compression;
  };

  struct MetadataIndexEntry {
    std::uint64_t offset, length;
    std::string name;
  };

  void release() {
    if (file_ != nullptr) std::fclose(file_);
    file_ = nullptr;
    if (zctx_ != nullptr) ZSTD_freeCCtx(zctx_);
    zctx_ = nullptr;
    if (lctx_ != nullptr) LZ4F_freeCompressionContext(lctx_);
    lctx_ = nullptr;
  }

  [[noreturn]] void fail(const std::string& what) const { throw McapError("mcap: '" + final_path_ + "': " + what); }
  [[noreturn]] void fail_errno(const std::string& what) const {
    throw McapError("mcap: '" + active_path_ + "': " + what + ": " + std::strerror(errno));
  }
  void check_usable() const {
    if (!open_) fail("writer is closed");
    if (failed_) fail("writer failed earlier");
  }

  // Hands bytes to the file; data-section bytes also go into the DataEnd CRC.
  void emit(const std::uint8_t* p, std::size_t n, bool data_section) {
    if (n == 0) return;
    if (std::fwrite(p, 1, n, file_) != n) {
      failed_ = true;
      fail_errno("write failed");
    }
    if (data_section) data_crc_ = crc_update(data_crc_, p, n);
    pos_ += n;
    stats_.file_bytes = pos_;
  }

  void insert_schema(const Schema& s) {
    scratch_.clear();
    put_schema_record(scratch_, s);
    emit(scratch_.data(), scratch_.size(), true);
    schemas_[s.id] = s;
    next_schema_id_ = std::max<std::uint32_t>(next_schema_id_, s.id + 1u);
  }

  void insert_channel(const Channel& c) {
    if (c.schema_id != 0 && schemas_.count(c.schema_id) == 0)
      fail("channel '" + c.topic + "' refers to unknown schema id " + std::to_string(c.schema_id));
    scratch_.clear();
    put_channel_record(scratch_, c);
    emit(scratch_.data(), scratch_.size(), true);
    if (channels_.size() <= c.id) channels_.resize(c.id + 1u);
    channels_[c.id].used = true;
    channels_[c.id].channel = c;
    next_channel_id_ = std::max<std::uint32_t>(next_channel_id_, c.id + 1u);
  }

  // Compresses the open chunk's records into compressed_ (or points at them when uncompressed).
  std::pair<const std::uint8_t*, std::size_t> compress() {
    const std::uint8_t* src = chunk_.data();
    const std::size_t n = chunk_.size();
    switch (opt_.compression) {
      case Compression::Zstd: {
        compressed_.resize(ZSTD_compressBound(n));
        std::size_t r = ZSTD_compressCCtx(zctx_, compressed_.data(), compressed_.size(), src, n, opt_.zstd_level);
        if (ZSTD_isError(r)) fail(std::string("zstd compression failed: ") + ZSTD_getErrorName(r));
        return {compressed_.data(), r};
      }
      case Compression::Lz4: {
        LZ4F_preferences_t prefs;
        std::memset(&prefs, 0, sizeof prefs);
        prefs.frameInfo.contentSize = n;
        const std::size_t cap = LZ4F_HEADER_SIZE_MAX + LZ4F_compressBound(n, &prefs) + LZ4F_compressBound(0, &prefs);
        compressed_.resize(cap);
        std::uint8_t* dst = compressed_.data();
        std::size_t used = LZ4F_compressBegin(lctx_, dst, cap, &prefs);
        if (!LZ4F_isError(used)) {
          std::size_t r = LZ4F_compressUpdate(lctx_, dst + used, cap - used, src, n, nullptr);
          if (LZ4F_isError(r)) {
            used = r;
          } else {
            used += r;
            r = LZ4F_compressEnd(lctx_, dst + used, cap - used, nullptr);
            used = LZ4F_isError(r) ? r : used + r;
          }
        }
        if (LZ4F_isError(used)) fail(std::string("lz4 compression failed: ") + LZ4F_getErrorName(used));
        return {dst, used};
      }
      case Compression::None:
        break;
    }
    return {src, n};
  }

  void close_chunk() {
    if (chunk_.empty()) return;
    try {
      write_chunk();
    } catch (...) {
      failed_ = true;  // the file may hold part of the chunk; only recover() can use it now
      throw;
    }
  }

  void write_chunk() {
    const std::uint64_t uncompressed_size = chunk_.size();
    const std::uint32_t crc = crc_update(0, chunk_.data(), chunk_.size());
    const auto [records, records_size] = compress();
    const char* compression = compression_name(opt_.compression);
    const std::size_t compression_len = std::strlen(compression);

    scratch_.clear();
    scratch_.put_u8(op::Chunk);
    scratch_.put_u64(kChunkFixed + 4 + compression_len + 8 + records_size);
    scratch_.put_u64(chunk_start_);
    scratch_.put_u64(chunk_end_);
    scratch_.put_u64(uncompressed_size);
    scratch_.put_u32(crc);
    scratch_.put_u32(static_cast<std::uint32_t>(compression_len));
    scratch_.put_bytes(compression, compression_len);
    scratch_.put_u64(records_size);

    ChunkIndexEntry entry;
    entry.start = chunk_start_;
    entry.end = chunk_end_;
    entry.offset = pos_;
    entry.length = scratch_.size() + records_size;
    entry.compressed_size = records_size;
    entry.uncompressed_size = uncompressed_size;
    entry.compression = compression;
    emit(scratch_.data(), scratch_.size(), true);
    emit(records, records_size, true);

    // One Message Index record per channel of the chunk, in channel id order.
    std::sort(chunk_channels_.begin(), chunk_channels_.end());
    scratch_.clear();
    entry.message_index_offsets.reserve(chunk_channels_.size());
    for (std::uint16_t id : chunk_channels_) {
      std::vector<IndexEntry>& index = channels_[id].index;
      entry.message_index_offsets.emplace_back(id, pos_ + scratch_.size());
      std::size_t at = scratch_.begin_record(op::MessageIndex);
      scratch_.put_u16(id);
      scratch_.put_u32(static_cast<std::uint32_t>(index.size() * 16));
      std::uint8_t* p = scratch_.grow(index.size() * 16);
      for (const IndexEntry& e : index) {
        store_u64(p, e.log_time);
        store_u64(p + 8, e.offset);
        p += 16;
      }
      scratch_.end_record(at);
      index.clear();
    }
    entry.message_index_length = scratch_.size();
    emit(scratch_.data(), scratch_.size(), true);

    chunk_index_.push_back(std::move(entry));
    ++stats_.chunks;
    chunk_.clear();
    chunk_channels_.clear();
    chunk_messages_ = 0;
    chunk_seen_ = false;
  }

  // DataEnd, summary (Schema, Channel, Statistics, ChunkIndex groups), Summary Offsets, Footer, magic.
  void write_tail() {
    scratch_.clear();
    scratch_.put_u8(op::DataEnd);
    scratch_.put_u64(kDataEndContent);
    scratch_.put_u32(data_crc_);
    emit(scratch_.data(), scratch_.size(), false);

    const std::uint64_t summary_start = pos_;
    ByteBuffer& b = scratch_;
    b.clear();
    struct Group {
      std::uint8_t opcode;
      std::uint64_t start, length;
    };
    std::vector<Group> groups;
    auto group = [&](std::uint8_t opcode, auto&& body) {
      std::size_t from = b.size();
      body();
      if (b.size() != from) groups.push_back({opcode, summary_start + from, b.size() - from});
    };
    group(op::Schema, [&] {
      for (const auto& [id, s] : schemas_) put_schema_record(b, s);
    });
    group(op::Channel, [&] {
      for (const ChannelState& c : channels_)
        if (c.used) put_channel_record(b, c.channel);
    });
    group(op::Statistics, [&] {
      std::size_t at = b.begin_record(op::Statistics);
      std::uint32_t channel_count = 0, with_messages = 0;
      for (const ChannelState& c : channels_) {
        channel_count += c.used ? 1 : 0;
        with_messages += c.count != 0 ? 1 : 0;
      }
      b.put_u64(stats_.messages);
      b.put_u16(static_cast<std::uint16_t>(schemas_.size()));
      b.put_u32(channel_count);
      b.put_u32(0);  // attachment_count
      b.put_u32(static_cast<std::uint32_t>(metadata_index_.size()));
      b.put_u32(static_cast<std::uint32_t>(chunk_index_.size()));
      b.put_u64(stats_.messages != 0 ? start_time_ : 0);
      b.put_u64(stats_.messages != 0 ? end_time_ : 0);
      b.put_u32(with_messages * 10u);  // channel_message_counts: Map<uint16, uint64>
      for (std::size_t id = 0; id < channels_.size(); ++id) {
        if (channels_[id].count == 0) continue;
        b.put_u16(static_cast<std::uint16_t>(id));
        b.put_u64(channels_[id].count);
      }
      b.end_record(at);
    });
    group(op::ChunkIndex, [&] {
      for (const ChunkIndexEntry& e : chunk_index_) {
        std::size_t at = b.begin_record(op::ChunkIndex);
        b.put_u64(e.start);
        b.put_u64(e.end);
        b.put_u64(e.offset);
        b.put_u64(e.length);
        b.put_u32(static_cast<std::uint32_t>(e.message_index_offsets.size() * 10));
        for (const auto& [id, offset] : e.message_index_offsets) {
          b.put_u16(id);
          b.put_u64(offset);
        }
        b.put_u64(e.message_index_length);
        b.put_u32(static_cast<std::uint32_t>(std::strlen(e.compression)));
        b.put_bytes(e.compression, std::strlen(e.compression));
        b.put_u64(e.compressed_size);
        b.put_u64(e.uncompressed_size);
        b.end_record(at);
      }
    });
    group(op::MetadataIndex, [&] {
      for (const MetadataIndexEntry& e : metadata_index_) {
        std::size_t at = b.begin_record(op::MetadataIndex);
        b.put_u64(e.offset);
        b.put_u64(e.length);
        b.put_string(e.name);
        b.end_record(at);
      }
    });
    const std::uint64_t summary_offset_start = summary_start + b.size();
    for (const Group& g : groups) {
      std::size_t at = b.begin_record(op::SummaryOffset);
      b.put_u8(g.opcode);
      b.put_u64(g.start);
      b.put_u64(g.length);
      b.end_record(at);
    }
    b.put_u8(op::Footer);
    b.put_u64(kFooterContent);
    b.put_u64(summary_start);
    b.put_u64(summary_offset_start);
    // summary_crc: every byte from summary_start through the footer's summary_offset_start field.
    b.put_u32(crc_update(0, b.data(), b.size()));
    b.put_bytes(kMagic, kMagicSize);
    emit(b.data(), b.size(), false);
  }

  std::string final_path_, active_path_;
  WriterOptions opt_;
  std::FILE* file_ = nullptr;
  bool open_ = false, failed_ = false;
  std::uint64_t pos_ = 0;
  std::uint32_t data_crc_ = 0;
  ZSTD_CCtx* zctx_ = nullptr;
  LZ4F_cctx* lctx_ = nullptr;

  std::map<std::uint16_t, Schema> schemas_;
  std::vector<ChannelState> channels_;  // by channel id
  std::uint32_t next_schema_id_ = 1, next_channel_id_ = 1;

  ByteBuffer chunk_, compressed_, scratch_;
  std::vector<std::uint16_t> chunk_channels_;  // channels with messages in the open chunk
  std::uint64_t chunk_messages_ = 0, chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_seen_ = false;
  std::uint64_t chunk_seen_at_ = 0;
  std::uint64_t start_time_ = 0, end_time_ = 0;
  std::vector<ChunkIndexEntry> chunk_index_;
  std::vector<MetadataIndexEntry> metadata_index_;
  mutable Writer::Stats stats_;
};

}  // namespace detail

Writer::Writer(const std::string& path, const WriterOptions& options) : Writer(path, options, path + ".active") {}

Writer::Writer(const std::string& path, const WriterOptions& options, const std::string& active_path)
    : impl_(std::make_unique<detail::WriterImpl>(path, options, active_path)) {}

Writer::~Writer() {
  try {
    impl_->close();
  } catch (...) {
  }
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  return impl_->add_schema(name, encoding, data);
}
std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  return impl_->add_channel(schema_id, topic, message_encoding, metadata);
}
void Writer::add_schema(const Schema& schema) { impl_->add_schema(schema); }
void Writer::add_channel(const Channel& channel) { impl_->add_channel(channel); }

void Writer::add_metadata(const std::string& name, const std::map<std::string, std::string>& metadata) {
  impl_->add_metadata(name, metadata);
}
void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size) {
  impl_->write(channel_id, sequence, log_time_ns, publish_time_ns, data, size);
}
void Writer::flush() { impl_->flush(); }
void Writer::flush_if_older(std::uint64_t now_ns, std::uint64_t max_age_ns) {
  impl_->flush_if_older(now_ns, max_age_ns);
}
void Writer::close() { impl_->close(); }
void Writer::discard() { impl_->discard(); }
bool Writer::is_open() const { return impl_->is_open(); }
const Writer::Stats& Writer::stats() const { return impl_->stats(); }
const std::string& Writer::final_path() const { return impl_->final_path(); }
const std::string& Writer::active_path() const { return impl_->active_path(); }

}  // namespace trep::mcap
