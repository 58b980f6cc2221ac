#pragma once
// Seeded garbage for the readers of every topic: valid samples serialized by the generated types
// (4-byte encapsulation header included), then truncated, bit-flipped, given huge length prefixes,
// NaN/inf doubles, out-of-range enums and bools, trailing bytes, or replaced by random bytes.
#include <trepPubSubTypes.h>

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "trep/inspect/payload.hpp"
#include "trep/inspect/raw_type.hpp"

namespace trep::test_support {

using Bytes = std::vector<std::uint8_t>;

// Payload offsets of the fields the targeted mutations hit (found by serializing two samples that
// differ in that field only: field_offset).
struct PayloadLayout {
  std::vector<std::size_t> enums;    // 4-byte enum values
  std::vector<std::size_t> bools;    // 1-byte booleans (Fast CDR accepts 0 and 1 only)
  std::vector<std::size_t> lengths;  // 4-byte sequence and string length prefixes
};

enum class Mutation { Truncate, BitFlips, HugeLength, NonFinite, BadEnum, BadBool, RandomBytes, TrailingBytes };
inline constexpr int kMutationKinds = 8;
const char* to_string(Mutation m);

class PayloadFuzzer {
 public:
  explicit PayloadFuzzer(std::uint32_t seed) : rng_(seed) {}
  // A mutated copy of `valid`, by a mutation chosen at random (returned in `kind`); never empty:
  // Fast DDS's receiver refuses an empty payload without acknowledging it, which stalls the
  // writer's reliable stream for good (test_fuzz sends one from a writer of its own).
  Bytes mutate(const Bytes& valid, const PayloadLayout& layout, Mutation& kind);
  std::size_t pick(std::size_t lo, std::size_t hi) { return std::uniform_int_distribution<std::size_t>(lo, hi)(rng_); }

 private:
  std::mt19937 rng_;
};

template <class PubSubType, class Msg>
Bytes serialize(const Msg& msg) {
  PubSubType type;
  Msg copy = msg;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&copy)());
  if (!type.serialize(&copy, &payload)) throw std::runtime_error("cannot serialize a valid sample");
  return Bytes(payload.data, payload.data + payload.length);
}

// Whether `bytes` decode as the type through the generated code (its exceptions count as failure).
template <class PubSubType, class Msg>
bool decodes(const Bytes& bytes, Msg& out) {
  return inspect::decode_typed<PubSubType>(bytes, out);
}

// `sent` as a reader in another process receives it: Fast DDS pads the payload of a DATA
// submessage to a multiple of 4 bytes, and the receiver cannot tell the padding (zeros) from data.
Bytes as_received(const Bytes& sent);

// The first offset where `a` and `b` differ, rounded down to a multiple of `align` (4: an enum or
// a length prefix, little-endian; 1: a bool).
std::size_t field_offset(const Bytes& a, const Bytes& b, std::size_t align);

// One topic as the fuzz writes it: a valid sample, its layout, a decoder and its QoS profiles.
struct FuzzTopic {
  std::string topic;
  std::string type_name;
  std::string writer_profile;
  Bytes valid;
  PayloadLayout layout;
  std::function<bool(const Bytes&)> decodes;
};
// Every topic the logger records (dds::kPlantStateTopic first), with plausible valid samples.
std::vector<FuzzTopic> fuzz_topics();

// Valid samples the mutations start from.
PlantState valid_state(std::uint64_t seq);
JointCommand valid_command(std::uint64_t seq);
TrajectoryPlan valid_plan(double t_origin_s);

// A raw writer's type: writes the bytes as given, of any length (shorter than the header too), under
// the real type's name so that the processes' typed readers match it.
class RawWriterType : public inspect::RawPubSubType {
 public:
  using inspect::RawPubSubType::RawPubSubType;
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
};

}  // namespace trep::test_support
