#pragma once
// A serialized sample (CDR, 4-byte encapsulation header included) into a sample of a type support:
// the one place the bytes of a log or a tool become a typed sample.
#include <fastdds/dds/topic/TopicDataType.hpp>

#include <cstdint>
#include <vector>

namespace trep::inspect {

// Whether `data` decodes into `sample` (created by `type`) through `type`; Fast CDR's exceptions
// (a short payload, a bad bool) count as failure.
bool deserialize_payload(eprosima::fastdds::dds::TopicDataType& type, const std::uint8_t* data, std::size_t size,
                         void* sample);

// The same through a generated type support, e.g. decode_typed<trep::PlantStatePubSubType>(bytes, state).
template <class PubSubType, class Msg>
bool decode_typed(const std::vector<std::uint8_t>& bytes, Msg& out) {
  PubSubType type;
  return deserialize_payload(type, bytes.data(), bytes.size(), &out);
}

}  // namespace trep::inspect
