// trep_mcap_bench: how fast trep::mcap::Writer records small messages.
//
// Writes N messages of B bytes on a few channels into one MCAP file with the chosen chunk
// compression, then reads the file back to check the count. The payload looks like a
// PlantState stream (CDR header, sequence number, time stamp, slowly varying doubles), so
// compression sees realistic data. The generator runs inside the timed loop (it costs a few
// multiplies per double), so the figure is a slight underestimate of the writer alone.
// Prints payload MB/s (payload bytes / wall time from opening the writer to the completed,
// renamed file), messages/s, file size and compression ratio; --json writes them to a file too
// (trep_bench reads it). Not a test.
#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "trep/components/command_line.hpp"
#include "trep/logger/mcap.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Payload generator, laid out like a CDR-encoded PlantState: the 4-byte encapsulation header,
// seq (uint64), stamp_s (double), then doubles (q, dq, base, tau, ...) up to the size, zero
// padded. Three of every four doubles are undamped oscillators advanced by a rotation each
// message (a few multiplies, no libm); every fourth is held for 100 messages, like a latched
// torque or a limit flag.
class PlantStatePattern {
 public:
  explicit PlantStatePattern(std::size_t size) : bytes_(size, 0) {
    const std::uint8_t cdr_header[4] = {0x00, 0x01, 0x00, 0x00};  // CDR little-endian
    std::memcpy(bytes_.data(), cdr_header, std::min<std::size_t>(size, 4));
    const std::size_t fields = size >= kFieldsAt ? (size - kFieldsAt) / 8 : 0;
    for (std::size_t i = 0; i < fields; ++i) {
      const double w = 2.0 * M_PI * (0.5 + 0.37 * static_cast<double>(i)) * kPeriodS;  // rad per message
      osc_.push_back(
          {0.0, 0.2 + 0.05 * static_cast<double>(i), std::cos(w), std::sin(w), 0.1 * static_cast<double>(i), 0.0});
    }
  }

  const std::uint8_t* next(std::uint64_t seq) {
    std::uint8_t* p = bytes_.data();
    const double stamp = static_cast<double>(seq) * kPeriodS;
    if (bytes_.size() >= 12) std::memcpy(p + 4, &seq, 8);
    if (bytes_.size() >= kFieldsAt) std::memcpy(p + 12, &stamp, 8);
    for (std::size_t i = 0; i < osc_.size(); ++i) {
      Oscillator& o = osc_[i];
      const double s = o.s * o.c + o.k * o.sn;
      o.k = o.k * o.c - o.s * o.sn;
      o.s = s;
      if (i % 4 != 3 || seq % kHoldMessages == 0) o.value = o.offset + o.s;
      std::memcpy(p + kFieldsAt + 8 * i, &o.value, 8);
    }
    return p;
  }

 private:
  static constexpr double kPeriodS = 1e-3;  // a 1 kHz control loop
  static constexpr std::size_t kFieldsAt = 20;
  static constexpr std::uint64_t kHoldMessages = 100;
  struct Oscillator {
    double s, k, c, sn, offset, value;  // state (amplitude sin, cos), rotation (cos w, sin w)
  };
  std::vector<std::uint8_t> bytes_;
  std::vector<Oscillator> osc_;
};

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trep_mcap_bench: trep::mcap::Writer throughput on PlantState-like messages"};
  std::uint64_t messages = 2'000'000;
  std::size_t size = 200;
  std::string compression = "zstd";
  std::string out_dir;
  int channels = 3;
  std::uint64_t period_ns = 1000;
  std::size_t chunk_size = 1 << 20;
  int zstd_level = 1;
  std::string json_file;
  app.add_option("--messages", messages, "number of messages")->check(CLI::PositiveNumber);
  app.add_option("--size", size, "payload bytes per message")->check(CLI::Range(std::size_t{1}, std::size_t{1} << 24));
  app.add_option("--compression", compression, "chunk compression")->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--out", out_dir, "directory for the file (kept); default: a temporary directory, removed")
      ->check(CLI::ExistingDirectory);
  app.add_option("--channels", channels, "channels the messages rotate over")->check(CLI::Range(1, 1000));
  app.add_option("--period-ns", period_ns, "log time step between messages");
  app.add_option("--chunk-size", chunk_size, "WriterOptions::chunk_size_bytes")->check(CLI::PositiveNumber);
  app.add_option("--zstd-level", zstd_level, "WriterOptions::zstd_level");
  app.add_option("--json", json_file, "also write the figures to this JSON file (written only if the read-back verifies)");
  if (const auto code = trep::parse_command_line(app, argc, argv, "trep_mcap_bench")) return *code;

  fs::path dir;
  bool temporary = out_dir.empty();
  if (temporary) {
    std::string tmpl = (fs::temp_directory_path() / "trep_mcap_bench.XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) {
      std::perror("trep_mcap_bench: mkdtemp");
      return 1;
    }
    dir = tmpl;
  } else {
    dir = out_dir;
  }
  const fs::path file = dir / ("bench_" + compression + ".mcap");
  int rc = 0;
  try {
    trep::mcap::WriterOptions options;
    options.compression = trep::mcap::parse_compression(compression);
    options.zstd_level = zstd_level;
    options.chunk_size_bytes = chunk_size;
    PlantStatePattern pattern(size);

    const auto t0 = Clock::now();
    std::uint64_t chunks = 0, uncompressed = 0;
    {
      trep::mcap::Writer writer(file.string(), options);
      const std::uint16_t schema = writer.add_schema("trep::PlantState", "omgidl", "struct PlantState { ... };");
      std::vector<std::uint16_t> ids;
      for (int c = 0; c < channels; ++c)
        ids.push_back(writer.add_channel(schema, "trep/bench/" + std::to_string(c), "cdr", {}));
      for (std::uint64_t i = 0; i < messages; ++i) {
        const std::uint64_t t = 1'700'000'000'000'000'000ull + i * period_ns;
        writer.write(ids[i % ids.size()], static_cast<std::uint32_t>(i), t, t, pattern.next(i), size);
      }
      writer.close();
      chunks = writer.stats().chunks;
      uncompressed = writer.stats().uncompressed_bytes;
    }
    const double write_s = seconds_since(t0);
    const std::uint64_t file_bytes = fs::file_size(file);
    const double payload = static_cast<double>(messages) * static_cast<double>(size);

    const auto t1 = Clock::now();
    std::uint64_t delivered = 0;
    const trep::mcap::FileInfo info = trep::mcap::read_file(
        file.string(), [&](const trep::mcap::Channel&, const trep::mcap::Message&) { ++delivered; });
    const double read_s = seconds_since(t1);

    const std::string level = compression == "zstd" ? " (level " + std::to_string(zstd_level) + ")" : "";
    std::printf("compression      %s%s, chunk size %zu B, %d channels, log time step %llu ns\n", compression.c_str(),
                level.c_str(), chunk_size, channels, static_cast<unsigned long long>(period_ns));
    std::printf("messages         %llu x %zu B = %.1f MB payload\n", static_cast<unsigned long long>(messages), size,
                payload / 1e6);
    std::printf("write            %.3f s  %.1f MB/s  %.0f messages/s\n", write_s, payload / 1e6 / write_s,
                static_cast<double>(messages) / write_s);
    std::printf("file             %llu B in %llu chunks; ratio %.2f (payload / file), %.2f (chunk records / file)\n",
                static_cast<unsigned long long>(file_bytes), static_cast<unsigned long long>(chunks),
                payload / static_cast<double>(file_bytes),
                static_cast<double>(uncompressed) / static_cast<double>(file_bytes));
    std::printf("read back        %.3f s  %.1f MB/s; %llu messages, complete=%s\n", read_s, payload / 1e6 / read_s,
                static_cast<unsigned long long>(delivered), info.complete ? "yes" : "no");
    if (!info.complete || info.messages != messages || delivered != messages) {
      std::fprintf(stderr, "trep_mcap_bench: verification failed: %llu of %llu messages read back%s%s\n",
                   static_cast<unsigned long long>(delivered), static_cast<unsigned long long>(messages),
                   info.error.empty() ? "" : "; ", info.error.c_str());
      rc = 1;
    } else {
      std::printf("verified         message count matches\n");
      if (!json_file.empty()) {
        std::ofstream json(json_file);
        json << fmt::format(
            "{{\"compression\": \"{}\", \"messages\": {}, \"message_bytes\": {}, \"write_s\": {:.9g}, "
            "\"write_mb_s\": {:.9g}, \"write_msg_s\": {:.9g}, \"file_bytes\": {}, \"read_mb_s\": {:.9g}}}\n",
            compression, messages, size, write_s, payload / 1e6 / write_s, static_cast<double>(messages) / write_s,
            file_bytes, payload / 1e6 / read_s);
        if (!json) throw std::runtime_error("cannot write " + json_file);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trep_mcap_bench: %s\n", e.what());
    rc = 1;
  }
  if (temporary) {
    std::error_code ec;
    fs::remove_all(dir, ec);
  } else {
    std::printf("kept             %s\n", file.string().c_str());
  }
  return rc;
}
