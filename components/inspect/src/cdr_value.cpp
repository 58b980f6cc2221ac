#include "cdr_value.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>
#include <fmt/format.h>

#include <map>
#include <stdexcept>

namespace trep::inspect::detail {

namespace xt = eprosima::fastrtps::types;
using eprosima::fastcdr::Cdr;

xt::DynamicType_ptr resolved(xt::DynamicType_ptr type) {
  for (int depth = 0; type && type->get_kind() == xt::TK_ALIAS && depth < 16; ++depth)
    type = type->get_descriptor()->get_base_type();
  return type;
}

std::vector<std::pair<xt::MemberId, xt::DynamicTypeMember*>> members_of(const xt::DynamicType_ptr& type) {
  std::map<xt::MemberId, xt::DynamicTypeMember*> by_id;
  type->get_all_members(by_id);
  return {by_id.begin(), by_id.end()};
}

namespace {

class Reader {
 public:
  Reader(const std::uint8_t* data, std::size_t size)
      : buffer_(reinterpret_cast<char*>(const_cast<std::uint8_t*>(data)), size),
        cdr_(buffer_, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR) {
    cdr_.read_encapsulation();
  }

  CdrValue value(const xt::DynamicType_ptr& declared, int depth) {
    const xt::DynamicType_ptr type = resolved(declared);
    if (depth > 64) throw std::runtime_error("types nested deeper than 64");
    CdrValue v;
    switch (type->get_kind()) {
      case xt::TK_STRUCTURE:
        for (const auto& [id, member] : members_of(type)) v.items.push_back(value(member->get_descriptor()->get_type(), depth + 1));
        return v;
      case xt::TK_ARRAY:
      case xt::TK_SEQUENCE: {
        std::uint32_t n = type->get_descriptor()->get_total_bounds();
        if (type->get_kind() == xt::TK_SEQUENCE) {
          cdr_ >> n;
          if (n > remaining()) throw std::runtime_error(fmt::format("a sequence of {} elements in {} bytes", n, remaining()));
        }
        const xt::DynamicType_ptr element = type->get_descriptor()->get_element_type();
        v.items.reserve(n);
        for (std::uint32_t i = 0; i < n; ++i) v.items.push_back(value(element, depth + 1));
        return v;
      }
      case xt::TK_STRING8: cdr_ >> v.text; return v;
      case xt::TK_BOOLEAN: {
        bool b = false;
        cdr_ >> b;  // throws unless 0 or 1, as the generated code does
        v.bits = b;
        return v;
      }
      case xt::TK_BYTE: case xt::TK_CHAR8: v.bits = read<std::uint8_t>(); return v;
      case xt::TK_INT16: case xt::TK_UINT16: v.bits = read<std::uint16_t>(); return v;
      case xt::TK_INT32: case xt::TK_UINT32: case xt::TK_FLOAT32: case xt::TK_ENUM: v.bits = read<std::uint32_t>(); return v;
      case xt::TK_INT64: case xt::TK_UINT64: case xt::TK_FLOAT64: v.bits = read<std::uint64_t>(); return v;
      default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(type->get_kind())));
    }
  }

 private:
  template <class T>
  std::uint64_t read() {
    T v = 0;
    cdr_ >> v;
    return v;
  }

  std::size_t remaining() {
    return buffer_.getBufferSize() - static_cast<std::size_t>(cdr_.getCurrentPosition() - buffer_.getBuffer());
  }

  eprosima::fastcdr::FastBuffer buffer_;
  Cdr cdr_;
};

}  // namespace

CdrValue read_cdr(const xt::DynamicType_ptr& type, const std::uint8_t* data, std::size_t size) {
  try {
    Reader reader(data, size);
    return reader.value(type, 0);
  } catch (const std::exception& e) {  // Fast CDR's: a short payload, a bool that is not 0 or 1
    throw std::runtime_error(fmt::format("payload of {} bytes does not decode as {}: {}", size, type->get_name(), e.what()));
  }
}

}  // namespace trep::inspect::detail
