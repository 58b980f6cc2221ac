// Pieces shared by the MCAP writer and reader: opcodes, little-endian encoding, a growable byte
// buffer that does not zero what it grows into.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

namespace trep::mcap::detail {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr std::size_t kMagicSize = sizeof(kMagic);
// Opcode (1 byte) + record content length (uint64).
inline constexpr std::size_t kRecordPrefix = 9;

namespace op {
inline constexpr std::uint8_t Header = 0x01;
inline constexpr std::uint8_t Footer = 0x02;
inline constexpr std::uint8_t Schema = 0x03;
inline constexpr std::uint8_t Channel = 0x04;
inline constexpr std::uint8_t Message = 0x05;
inline constexpr std::uint8_t Chunk = 0x06;
inline constexpr std::uint8_t MessageIndex = 0x07;
inline constexpr std::uint8_t ChunkIndex = 0x08;
inline constexpr std::uint8_t Attachment = 0x09;
inline constexpr std::uint8_t AttachmentIndex = 0x0A;
inline constexpr std::uint8_t Statistics = 0x0B;
inline constexpr std::uint8_t Metadata = 0x0C;
inline constexpr std::uint8_t MetadataIndex = 0x0D;
inline constexpr std::uint8_t SummaryOffset = 0x0E;
inline constexpr std::uint8_t DataEnd = 0x0F;
}  // namespace op

// Footer content: summary_start, summary_offset_start (uint64), summary_crc (uint32).
inline constexpr std::uint64_t kFooterContent = 8 + 8 + 4;
inline constexpr std::uint64_t kDataEndContent = 4;
// Message record content before the payload: channel_id, sequence, log_time, publish_time.
inline constexpr std::size_t kMessageFixed = 2 + 4 + 8 + 8;
// Chunk content before the compression string: start, end, uncompressed_size, uncompressed_crc.
inline constexpr std::size_t kChunkFixed = 8 + 8 + 8 + 4;

// Little-endian stores/loads, byte by byte (the compiler turns them into single moves).
inline void store_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void store_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void store_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t load_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
inline std::uint32_t load_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::uint64_t load_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// A byte vector that grows geometrically without value-initialising, so appending to a buffer
// that has reached its working size never allocates.
class ByteBuffer {
 public:
  ByteBuffer() = default;
  ByteBuffer(const ByteBuffer&) = delete;
  ByteBuffer& operator=(const ByteBuffer&) = delete;
  ~ByteBuffer() { std::free(data_); }

  std::uint8_t* data() { return data_; }
  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  void clear() { size_ = 0; }

  void reserve(std::size_t capacity) {
    if (capacity <= capacity_) return;
    void* p = std::realloc(data_, capacity);
    if (p == nullptr) throw std::bad_alloc();
    data_ = static_cast<std::uint8_t*>(p);
    capacity_ = capacity;
  }
  // Makes room for `n` more bytes and returns where they go; commit(n) after filling them.
  std::uint8_t* grow(std::size_t n) {
    if (size_ + n > capacity_) reserve(std::max<std::size_t>(size_ + n, capacity_ * 2 + 64));
    std::uint8_t* p = data_ + size_;
    size_ += n;
    return p;
  }
  void resize(std::size_t n) {
    reserve(n);
    size_ = n;
  }

  void put_u8(std::uint8_t v) { *grow(1) = v; }
  void put_u16(std::uint16_t v) { store_u16(grow(2), v); }
  void put_u32(std::uint32_t v) { store_u32(grow(4), v); }
  void put_u64(std::uint64_t v) { store_u64(grow(8), v); }
  void put_bytes(const void* p, std::size_t n) {
    if (n != 0) std::memcpy(grow(n), p, n);
  }
  void put_string(const std::string& s) {
    put_u32(static_cast<std::uint32_t>(s.size()));
    put_bytes(s.data(), s.size());
  }
  // Record prefix with a content length to be filled in by end_record(); returns its position.
  std::size_t begin_record(std::uint8_t opcode) {
    std::size_t at = size_;
    put_u8(opcode);
    put_u64(0);
    return at;
  }
  void end_record(std::size_t at) { store_u64(data_ + at + 1, size_ - at - kRecordPrefix); }

 private:
  std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0, capacity_ = 0;
};

}  // namespace trep::mcap::detail
