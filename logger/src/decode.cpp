#include "trep/logger/decode.hpp"

#include <fastrtps/types/DynamicData.h>
#include <fastrtps/types/DynamicDataFactory.h>
#include <fastrtps/types/DynamicPubSubType.h>
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>
#include <fastrtps/types/TypeObjectFactory.h>
#include <fmt/format.h>
#include <trepTypeObject.h>

#include <cstring>
#include <map>
#include <stdexcept>

namespace trep::logger {

namespace xt = eprosima::fastrtps::types;

struct DynamicDecoder::Impl {
  xt::DynamicType_ptr type;
  std::unique_ptr<xt::DynamicPubSubType> pubsub;
};

namespace {

std::string number(double v) { return fmt::format("{:.17g}", v); }

// The value of element `id` (a member id, or an index inside a collection) of kind `kind`.
std::string scalar(xt::DynamicData* d, xt::MemberId id, xt::TypeKind kind) {
  switch (kind) {
    case xt::TK_FLOAT64: return number(d->get_float64_value(id));
    case xt::TK_FLOAT32: return number(d->get_float32_value(id));
    case xt::TK_UINT64: return std::to_string(d->get_uint64_value(id));
    case xt::TK_INT64: return std::to_string(d->get_int64_value(id));
    case xt::TK_UINT32: return std::to_string(d->get_uint32_value(id));
    case xt::TK_INT32: return std::to_string(d->get_int32_value(id));
    case xt::TK_UINT16: return std::to_string(d->get_uint16_value(id));
    case xt::TK_INT16: return std::to_string(d->get_int16_value(id));
    case xt::TK_BYTE: return std::to_string(d->get_byte_value(id));
    case xt::TK_CHAR8: return std::string(1, d->get_char8_value(id));
    case xt::TK_BOOLEAN: return d->get_bool_value(id) ? "1" : "0";
    case xt::TK_STRING8: return d->get_string_value(id);
    case xt::TK_ENUM: return d->get_enum_value(id);
    default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(kind)));
  }
}

void walk(xt::DynamicData* data, const xt::DynamicType_ptr& type, const std::string& prefix, std::vector<Field>& out);

void walk_value(xt::DynamicData* parent, xt::MemberId id, const xt::DynamicType_ptr& type, const std::string& name,
                std::vector<Field>& out) {
  const xt::TypeKind kind = type->get_kind();
  if (kind == xt::TK_STRUCTURE) {
    xt::DynamicData* nested = parent->loan_value(id);
    walk(nested, type, name + ".", out);
    parent->return_loaned_value(nested);
  } else if (kind == xt::TK_ARRAY || kind == xt::TK_SEQUENCE) {
    xt::DynamicData* items = parent->loan_value(id);
    const xt::DynamicType_ptr element = type->get_descriptor()->get_element_type();
    const std::uint32_t n = items->get_item_count();
    for (std::uint32_t i = 0; i < n; ++i) walk_value(items, i, element, fmt::format("{}[{}]", name, i), out);
    parent->return_loaned_value(items);
  } else {
    out.push_back({name, scalar(parent, id, kind)});
  }
}

void walk(xt::DynamicData* data, const xt::DynamicType_ptr& type, const std::string& prefix, std::vector<Field>& out) {
  std::map<xt::MemberId, xt::DynamicTypeMember*> members;
  type->get_all_members(members);
  for (const auto& [id, member] : members)
    walk_value(data, id, member->get_descriptor()->get_type(), prefix + member->get_name(), out);
}

}  // namespace

DynamicDecoder::DynamicDecoder(const std::string& type_name) : impl_(std::make_unique<Impl>()) {
  registertrepTypes();
  auto* factory = xt::TypeObjectFactory::get_instance();
  const xt::TypeIdentifier* id = factory->get_type_identifier(type_name, true);
  const xt::TypeObject* object = factory->get_type_object(type_name, true);
  if (id == nullptr || object == nullptr)
    throw std::invalid_argument(fmt::format("type '{}' is not defined in idl/trep.idl", type_name));
  impl_->type = factory->build_dynamic_type(type_name, id, object);
  if (!impl_->type) throw std::invalid_argument(fmt::format("cannot build a dynamic type for '{}'", type_name));
  impl_->pubsub = std::make_unique<xt::DynamicPubSubType>(impl_->type);
}

DynamicDecoder::~DynamicDecoder() = default;

void DynamicDecoder::decode(const std::uint8_t* data, std::size_t size, std::vector<Field>& out) const {
  out.clear();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  xt::DynamicData_ptr sample(xt::DynamicDataFactory::get_instance()->create_data(impl_->type));
  bool ok = false;
  try {
    ok = impl_->pubsub->deserialize(&payload, sample.get());
  } catch (const std::exception&) {
    ok = false;  // Fast CDR throws NotEnoughMemoryException on a short payload
  }
  if (!ok) throw std::runtime_error(fmt::format("payload of {} bytes does not decode as {}", size, impl_->type->get_name()));
  try {
    walk(sample.get(), impl_->type, "", out);
  } catch (const std::runtime_error&) {
    throw;
  } catch (...) {
    // DynamicData's getters throw a bare ReturnCode_t for a value the type does not define (an enum's).
    throw std::runtime_error(
        fmt::format("payload of {} bytes does not decode as {}: a value outside the type", size, impl_->type->get_name()));
  }
}

}  // namespace trep::logger
