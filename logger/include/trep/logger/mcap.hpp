// A small MCAP (https://mcap.dev/spec, major version 0) writer and reader, independent of DDS.
//
// The writer puts every message in a chunk (zstd, lz4 frame or uncompressed), follows each chunk
// with its Message Index records and ends the file with DataEnd, a summary section (Schema,
// Channel, Statistics, Chunk Index groups), Summary Offset records, the Footer and the magic.
// The file is written as `path + ".active"` and renamed to `path` once complete, so a finished
// recording never has the suffix; recover() turns what a crash left into an indexed file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace trep::mcap {

enum class Compression { None, Zstd, Lz4 };

// "zstd", "lz4" or "none" (also "" for none); throws std::invalid_argument for anything else.
Compression parse_compression(const std::string& name);
// The chunk `compression` field for `c`: "zstd", "lz4" or "".
const char* compression_name(Compression c);

struct WriterOptions {
  Compression compression = Compression::Zstd;
  int zstd_level = 1;
  std::size_t chunk_size_bytes = 1 << 20;         // close a chunk once its uncompressed records reach this
  std::uint64_t chunk_duration_ns = 100'000'000;  // ... or once it spans this much log time
  std::string profile = "";                       // Header.profile
  std::string library = "trep-logger";            // Header.library
};

// One-line messages that name the file.
class McapError : public std::runtime_error {
  using runtime_error::runtime_error;
};

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::vector<std::uint8_t> data;
};

namespace detail {
class WriterImpl;
}

// Not thread-safe: call from one thread, or serialise the calls (e.g. write() from DDS listeners
// and flush_if_older() from a timer) with a mutex.
class Writer {
 public:
  // Writes to `path + ".active"`; close() completes the file and renames it to `path`.
  Writer(const std::string& path, const WriterOptions& options);  // throws McapError
  // Same, but writes to `active_path` instead of `path + ".active"` until close().
  Writer(const std::string& path, const WriterOptions& options, const std::string& active_path);
  ~Writer();  // close() if still open; never throws
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Ids are assigned 1, 2, ... (one past the largest id in use). Schema/Channel records go to the
  // data section at once (outside chunks) and are repeated in the summary. Throws McapError.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  // schema_id 0 means "no schema"; any other id must have been added.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata);
  // With the caller's id (e.g. when copying a file): the id must be unused (schema id not 0).
  void add_schema(const Schema& schema);
  void add_channel(const Channel& channel);
  // A Metadata record (ends the open chunk first; indexed in the summary).
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& metadata);

  // Appends a Message record to the open chunk (opening one if needed). A chunk is closed before
  // a message whose log time would make it span more than chunk_duration_ns, and after a message
  // that makes its records reach chunk_size_bytes or its span reach chunk_duration_ns.
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             const std::uint8_t* data, std::size_t size);
  // Ends the open chunk (if any) and pushes it to the OS (fflush; no fsync) so a crash keeps it.
  void flush();
  // flush() if the open chunk was started `max_age_ns` or more ago by the caller's clock
  // `now_ns`. The writer does not read any clock itself: a chunk's start is the `now_ns` of the
  // first call that sees it open, so with a timer of period P a chunk stays open at most about
  // max_age_ns + P.
  void flush_if_older(std::uint64_t now_ns, std::uint64_t max_age_ns);
  // Final chunk, DataEnd, summary, footer, magic; rename .active -> final. Idempotent.
  void close();
  // Stops without completing: closes and deletes the active file (nothing is renamed).
  void discard();
  bool is_open() const;

  struct Stats {
    std::uint64_t messages = 0;            // written so far (including the open chunk)
    std::uint64_t chunks = 0;              // chunks written to the file
    std::uint64_t uncompressed_bytes = 0;  // chunk records (Message records) appended so far
    std::uint64_t file_bytes = 0;          // bytes handed to the file so far
    std::map<std::uint16_t, std::uint64_t> messages_per_channel;
  };
  const Stats& stats() const;
  const std::string& final_path() const;
  const std::string& active_path() const;

 private:
  std::unique_ptr<detail::WriterImpl> impl_;
};

struct FileInfo {
  bool complete = false;         // footer, summary and CRCs intact (and consistent with the data)
  std::string error;             // first problem found ("" when complete); one line
  std::string compression;       // of the chunks ("zstd", "lz4", "" or "mixed")
  std::string profile, library;  // from the Header
  std::vector<Schema> schemas;
  std::vector<Channel> channels;
  std::vector<std::pair<std::string, std::map<std::string, std::string>>> metadata;  // Metadata records, in file order
  std::map<std::uint16_t, std::uint64_t> message_count;  // per channel
  std::uint64_t messages = 0, chunks = 0, start_time_ns = 0, end_time_ns = 0;
  std::uint64_t corrupt_chunks = 0;  // chunks skipped (bad CRC, bad compressed data)
  std::uint64_t valid_bytes = 0;     // bytes up to the end of the last whole record (for truncated files)
  std::uint64_t file_bytes = 0;      // size of the file
  // What the summary section holds (a valid file may have none): a reader can seek only with an index.
  bool has_summary = false, has_statistics = false, has_chunk_index = false;
};

// Streams the data section record by record, checking every CRC; a truncated or corrupt tail
// ends the scan (FileInfo.complete = false) instead of throwing; a file that is not MCAP throws
// McapError. A chunk whose records fail their CRC (or do not decompress) is skipped whole (none of
// its messages is delivered) and the scan goes on with the next record. Messages are delivered in
// file order; `Message::data` is reused between calls.
FileInfo read_file(const std::string& path, const std::function<void(const Channel&, const Message&)>& on_message = {});
// The same, handing over each schema too, before the first message of a channel that uses it.
FileInfo read_file(const std::string& path, const std::function<void(const Schema&)>& on_schema,
                   const std::function<void(const Channel&, const Message&)>& on_message);

// Rewrites what is readable of `in` (e.g. a .mcap.active left by a kill -9) into a complete,
// indexed `out` (written as `out + ".recover"`, then renamed; `in` may equal `out`). Schema and
// channel ids are kept; messages are re-chunked with `options` (an empty options.profile takes
// the input's profile). Throws McapError if `in` is not MCAP or `out` cannot be written.
struct RecoverReport {
  std::uint64_t messages = 0;       // messages copied
  std::uint64_t chunks = 0;         // whole chunks of `in` that were read
  std::uint64_t output_chunks = 0;  // chunks of `out` (re-chunked with the writer's bounds)
  std::uint64_t dropped_bytes = 0;  // bytes of `in` not carried over: truncated tail and skipped chunks
};
RecoverReport recover(const std::string& in, const std::string& out, const WriterOptions& options = {});

}  // namespace trep::mcap
