#include "trep/inspect/payload.hpp"

#include <cstring>
#include <exception>

namespace trep::inspect {

bool deserialize_payload(eprosima::fastdds::dds::TopicDataType& type, const std::uint8_t* data, std::size_t size,
                         void* sample) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  try {
    return type.deserialize(&payload, sample);
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace trep::inspect
