#pragma once
// A sample read from its CDR payload by its DynamicType into plain values, scalars kept as their
// bits: Fast DDS 2.9's DynamicData drops the sign of a -0.0 inside an array (it stores only elements
// that differ from the default), so the decoder and the converter read the payload themselves.
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeMember.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace trep::inspect::detail {

struct CdrValue {
  std::uint64_t bits = 0;       // scalars (a double bit for bit, an int16 as its 16 bits) and enum values
  std::string text;             // strings
  std::vector<CdrValue> items;  // structures: the members in declaration order; arrays and sequences: the elements
};

// A typedef's underlying type.
eprosima::fastrtps::types::DynamicType_ptr resolved(eprosima::fastrtps::types::DynamicType_ptr type);
// Members in declaration (id) order.
std::vector<std::pair<eprosima::fastrtps::types::MemberId, eprosima::fastrtps::types::DynamicTypeMember*>> members_of(
    const eprosima::fastrtps::types::DynamicType_ptr& type);

// The payload (plain CDR of either endianness, encapsulation header included) as `type` lays it out.
// Throws std::runtime_error "payload of N bytes does not decode as TYPE: why".
CdrValue read_cdr(const eprosima::fastrtps::types::DynamicType_ptr& type, const std::uint8_t* data, std::size_t size);

}  // namespace trep::inspect::detail
