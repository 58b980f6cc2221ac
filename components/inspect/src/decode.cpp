#include "trep/inspect/decode.hpp"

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
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace trep::inspect {

namespace xt = eprosima::fastrtps::types;
using json = nlohmann::ordered_json;  // members in declaration order

struct DynamicDecoder::Impl {
  xt::DynamicType_ptr type;
  std::unique_ptr<xt::DynamicPubSubType> pubsub;
};

namespace {

std::string number(double v) { return fmt::format("{:.17g}", v); }

// A typedef's underlying type.
xt::DynamicType_ptr resolved(xt::DynamicType_ptr type) {
  for (int depth = 0; type && type->get_kind() == xt::TK_ALIAS && depth < 16; ++depth)
    type = type->get_descriptor()->get_base_type();
  return type;
}

// Members in declaration (id) order.
std::map<xt::MemberId, xt::DynamicTypeMember*> members_of(const xt::DynamicType_ptr& type) {
  std::map<xt::MemberId, xt::DynamicTypeMember*> members;
  type->get_all_members(members);
  return members;
}

std::string enum_literal(xt::DynamicData* d, xt::MemberId id) {
  std::string text;
  if (d->get_enum_value(text, id) == xt::ReturnCode_t::RETCODE_OK) return text;
  std::uint32_t value = 0;
  d->get_enum_value(value, id);
  return std::to_string(value);
}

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
    case xt::TK_ENUM: return enum_literal(d, id);
    default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(kind)));
  }
}

json scalar_json(xt::DynamicData* d, xt::MemberId id, xt::TypeKind kind) {
  switch (kind) {
    case xt::TK_FLOAT64: {
      const double v = d->get_float64_value(id);
      return std::isfinite(v) ? json(v) : json(number(v));  // JSON has no NaN or infinity
    }
    case xt::TK_FLOAT32: {
      const double v = d->get_float32_value(id);
      return std::isfinite(v) ? json(v) : json(number(v));
    }
    case xt::TK_UINT64: return d->get_uint64_value(id);
    case xt::TK_INT64: return d->get_int64_value(id);
    case xt::TK_UINT32: return d->get_uint32_value(id);
    case xt::TK_INT32: return d->get_int32_value(id);
    case xt::TK_UINT16: return d->get_uint16_value(id);
    case xt::TK_INT16: return d->get_int16_value(id);
    case xt::TK_BYTE: return d->get_byte_value(id);
    case xt::TK_CHAR8: return std::string(1, d->get_char8_value(id));
    case xt::TK_BOOLEAN: return d->get_bool_value(id);
    case xt::TK_STRING8: return d->get_string_value(id);
    case xt::TK_ENUM: return enum_literal(d, id);
    default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(kind)));
  }
}

void walk(xt::DynamicData* data, const xt::DynamicType_ptr& type, const std::string& prefix, std::vector<Field>& out);
json walk_json(xt::DynamicData* data, const xt::DynamicType_ptr& type);

void walk_value(xt::DynamicData* parent, xt::MemberId id, const xt::DynamicType_ptr& declared, const std::string& name,
                std::vector<Field>& out) {
  const xt::DynamicType_ptr type = resolved(declared);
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
  for (const auto& [id, member] : members_of(type))
    walk_value(data, id, member->get_descriptor()->get_type(), prefix + member->get_name(), out);
}

json walk_value_json(xt::DynamicData* parent, xt::MemberId id, const xt::DynamicType_ptr& declared) {
  const xt::DynamicType_ptr type = resolved(declared);
  const xt::TypeKind kind = type->get_kind();
  if (kind == xt::TK_STRUCTURE) {
    xt::DynamicData* nested = parent->loan_value(id);
    json value = walk_json(nested, type);
    parent->return_loaned_value(nested);
    return value;
  }
  if (kind == xt::TK_ARRAY || kind == xt::TK_SEQUENCE) {
    xt::DynamicData* items = parent->loan_value(id);
    const xt::DynamicType_ptr element = type->get_descriptor()->get_element_type();
    json value = json::array();
    const std::uint32_t n = items->get_item_count();
    for (std::uint32_t i = 0; i < n; ++i) value.push_back(walk_value_json(items, i, element));
    parent->return_loaned_value(items);
    return value;
  }
  return scalar_json(parent, id, kind);
}

json walk_json(xt::DynamicData* data, const xt::DynamicType_ptr& type) {
  json object = json::object();
  for (const auto& [id, member] : members_of(type))
    object[member->get_name()] = walk_value_json(data, id, member->get_descriptor()->get_type());
  return object;
}

const char* kind_name(xt::TypeKind kind) {
  switch (kind) {
    case xt::TK_BOOLEAN: return "boolean";
    case xt::TK_BYTE: return "octet";
    case xt::TK_INT16: return "int16";
    case xt::TK_INT32: return "int32";
    case xt::TK_INT64: return "int64";
    case xt::TK_UINT16: return "uint16";
    case xt::TK_UINT32: return "uint32";
    case xt::TK_UINT64: return "uint64";
    case xt::TK_FLOAT32: return "float";
    case xt::TK_FLOAT64: return "double";
    case xt::TK_FLOAT128: return "long double";
    case xt::TK_CHAR8: return "char";
    case xt::TK_CHAR16: return "wchar";
    case xt::TK_STRING8: return "string";
    case xt::TK_STRING16: return "wstring";
    case xt::TK_ENUM: return "enum";
    case xt::TK_BITMASK: return "bitmask";
    case xt::TK_STRUCTURE: return "struct";
    case xt::TK_UNION: return "union";
    case xt::TK_BITSET: return "bitset";
    case xt::TK_MAP: return "map";
    default: return "?";
  }
}

// "double[3]", "sequence<trep::TrajectorySegment>", "enum trep::PlantSource", ...
std::string type_text(const xt::DynamicType_ptr& declared) {
  const xt::DynamicType_ptr type = resolved(declared);
  const xt::TypeKind kind = type->get_kind();
  const auto* d = type->get_descriptor();
  if (kind == xt::TK_ARRAY) {
    std::string dims;
    for (std::uint32_t i = 0; i < d->get_bounds_size(); ++i) dims += fmt::format("[{}]", d->get_bounds(i));
    return type_text(d->get_element_type()) + dims;
  }
  if (kind == xt::TK_SEQUENCE) {
    const std::uint32_t bound = d->get_bounds(0);
    const bool bounded = bound != 0 && bound != std::numeric_limits<std::uint32_t>::max() && bound != 100;
    return fmt::format("sequence<{}{}>", type_text(d->get_element_type()), bounded ? fmt::format(", {}", bound) : "");
  }
  if (kind == xt::TK_STRUCTURE || kind == xt::TK_ENUM || kind == xt::TK_UNION || kind == xt::TK_BITMASK)
    return fmt::format("{} {}", kind_name(kind), type->get_name());
  return kind_name(kind);
}

void describe(const xt::DynamicType_ptr& declared, const std::string& indent, std::string& out, int depth) {
  const xt::DynamicType_ptr type = resolved(declared);
  if (depth > 16) return;
  xt::DynamicType_ptr inner = type;
  while (inner && (inner->get_kind() == xt::TK_ARRAY || inner->get_kind() == xt::TK_SEQUENCE))
    inner = resolved(inner->get_descriptor()->get_element_type());
  if (!inner) return;
  if (inner->get_kind() == xt::TK_STRUCTURE) {
    for (const auto& [id, member] : members_of(inner)) {
      const xt::DynamicType_ptr t = member->get_descriptor()->get_type();
      out += fmt::format("{}{}: {}\n", indent, member->get_name(), type_text(t));
      describe(t, indent + "  ", out, depth + 1);
    }
  } else if (inner->get_kind() == xt::TK_ENUM) {
    std::vector<std::string> literals;
    for (const auto& [id, member] : members_of(inner)) literals.push_back(member->get_name());
    out += fmt::format("{}{{{}}}\n", indent, fmt::join(literals, ", "));
  }
}

// --- encoding ---------------------------------------------------------------------------------

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw std::invalid_argument(fmt::format("{}: {}", path.empty() ? "sample" : path, what));
}

template <class T>
T as_number(const YAML::Node& node, const std::string& path, const char* what) {
  if (!node.IsScalar()) bad(path, fmt::format("expected {}", what));
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    bad(path, fmt::format("expected {}, got '{}'", what, node.Scalar()));
  }
}

template <class T>
T as_integer(const YAML::Node& node, const std::string& path, const char* what) {
  const std::string text = node.IsScalar() ? node.Scalar() : "";
  if (!node.IsScalar() || text.empty() || text.find_first_not_of("+-0123456789") != std::string::npos)
    bad(path, fmt::format("expected {}{}", what, text.empty() ? "" : fmt::format(", got '{}'", text)));
  return as_number<T>(node, path, what);
}

void set_scalar(xt::DynamicData* d, xt::MemberId id, const xt::DynamicType_ptr& type, const YAML::Node& node,
                const std::string& path) {
  const xt::TypeKind kind = type->get_kind();
  xt::ReturnCode_t rc = xt::ReturnCode_t::RETCODE_OK;
  switch (kind) {
    case xt::TK_FLOAT64: rc = d->set_float64_value(as_number<double>(node, path, "a number"), id); break;
    case xt::TK_FLOAT32: rc = d->set_float32_value(as_number<float>(node, path, "a number"), id); break;
    case xt::TK_UINT64: rc = d->set_uint64_value(as_integer<std::uint64_t>(node, path, "an unsigned integer"), id); break;
    case xt::TK_INT64: rc = d->set_int64_value(as_integer<std::int64_t>(node, path, "an integer"), id); break;
    case xt::TK_UINT32: rc = d->set_uint32_value(as_integer<std::uint32_t>(node, path, "an unsigned 32-bit integer"), id); break;
    case xt::TK_INT32: rc = d->set_int32_value(as_integer<std::int32_t>(node, path, "a 32-bit integer"), id); break;
    case xt::TK_UINT16: rc = d->set_uint16_value(as_integer<std::uint16_t>(node, path, "an unsigned 16-bit integer"), id); break;
    case xt::TK_INT16: rc = d->set_int16_value(as_integer<std::int16_t>(node, path, "a 16-bit integer"), id); break;
    case xt::TK_BYTE: {
      const int v = as_integer<int>(node, path, "an octet 0..255");
      if (v < 0 || v > 255) bad(path, fmt::format("expected an octet 0..255, got {}", v));
      rc = d->set_byte_value(static_cast<xt::octet>(v), id);
      break;
    }
    case xt::TK_CHAR8: {
      const std::string text = node.IsScalar() ? node.Scalar() : "";
      if (text.size() != 1) bad(path, "expected one character");
      rc = d->set_char8_value(text[0], id);
      break;
    }
    case xt::TK_BOOLEAN: {
      bool v = false;
      if (!node.IsScalar() || !YAML::convert<bool>::decode(node, v))
        bad(path, fmt::format("expected true or false{}", node.IsScalar() ? fmt::format(", got '{}'", node.Scalar()) : ""));
      rc = d->set_bool_value(v, id);
      break;
    }
    case xt::TK_STRING8:
      if (!node.IsScalar()) bad(path, "expected a string");
      rc = d->set_string_value(node.Scalar(), id);
      break;
    case xt::TK_ENUM: {
      if (!node.IsScalar()) bad(path, "expected an enum literal");
      std::vector<std::string> literals;
      for (const auto& [lid, member] : members_of(type)) literals.push_back(member->get_name());
      if (std::find(literals.begin(), literals.end(), node.Scalar()) == literals.end())
        bad(path, fmt::format("expected one of {}, got '{}'", fmt::join(literals, ", "), node.Scalar()));
      rc = d->set_enum_value(node.Scalar(), id);
      break;
    }
    default: bad(path, fmt::format("cannot set a member of kind {}", kind_name(kind)));
  }
  if (rc != xt::ReturnCode_t::RETCODE_OK) bad(path, "the value was refused");
}

void fill_struct(xt::DynamicData* data, const xt::DynamicType_ptr& type, const YAML::Node& node, const std::string& path);

void fill_value(xt::DynamicData* parent, xt::MemberId id, const xt::DynamicType_ptr& declared, const YAML::Node& node,
                const std::string& path) {
  const xt::DynamicType_ptr type = resolved(declared);
  const xt::TypeKind kind = type->get_kind();
  if (kind == xt::TK_STRUCTURE) {
    xt::DynamicData* nested = parent->loan_value(id);
    try {
      fill_struct(nested, type, node, path);
    } catch (...) {
      parent->return_loaned_value(nested);
      throw;
    }
    parent->return_loaned_value(nested);
  } else if (kind == xt::TK_ARRAY || kind == xt::TK_SEQUENCE) {
    if (!node.IsSequence()) bad(path, "expected a list");
    const auto* d = type->get_descriptor();
    const xt::DynamicType_ptr element = resolved(d->get_element_type());
    if (kind == xt::TK_ARRAY && d->get_bounds_size() != 1) bad(path, "multi-dimensional arrays are not supported");
    if (kind == xt::TK_ARRAY && node.size() != d->get_bounds(0))
      bad(path, fmt::format("expected {} values, got {}", d->get_bounds(0), node.size()));
    xt::DynamicData* items = parent->loan_value(id);
    try {
      for (std::size_t i = 0; i < node.size(); ++i) {
        xt::MemberId item = static_cast<xt::MemberId>(i);
        if (kind == xt::TK_SEQUENCE && items->insert_sequence_data(item) != xt::ReturnCode_t::RETCODE_OK)
          bad(path, fmt::format("cannot hold more than {} values", i));
        fill_value(items, item, element, node[i], fmt::format("{}[{}]", path, i));
      }
    } catch (...) {
      parent->return_loaned_value(items);
      throw;
    }
    parent->return_loaned_value(items);
  } else {
    set_scalar(parent, id, type, node, path);
  }
}

void fill_struct(xt::DynamicData* data, const xt::DynamicType_ptr& type, const YAML::Node& node, const std::string& path) {
  if (!node.IsMap()) bad(path, fmt::format("expected a mapping of {}'s members", type->get_name()));
  const auto members = members_of(type);
  for (const auto& entry : node) {
    const std::string key = entry.first.Scalar();
    const std::string member_path = path.empty() ? key : path + "." + key;
    const xt::DynamicTypeMember* found = nullptr;
    xt::MemberId found_id = 0;
    for (const auto& [id, member] : members)
      if (member->get_name() == key) found = member, found_id = id;
    if (found == nullptr) {
      std::vector<std::string> names;
      for (const auto& [id, member] : members) names.push_back(member->get_name());
      bad(member_path, fmt::format("{} has no such member (members: {})", type->get_name(), fmt::join(names, ", ")));
    }
    fill_value(data, found_id, found->get_descriptor()->get_type(), entry.second, member_path);
  }
}

}  // namespace

xt::DynamicType_ptr compiled_type(const std::string& type_name) {
  static std::once_flag registered;
  std::call_once(registered, [] { registertrepTypes(); });
  auto* factory = xt::TypeObjectFactory::get_instance();
  const xt::TypeIdentifier* id = factory->get_type_identifier(type_name, true);
  const xt::TypeObject* object = factory->get_type_object(type_name, true);
  if (id == nullptr || object == nullptr) return xt::DynamicType_ptr();
  // Only the types of our IDL: the factory also holds what discovery added.
  if (type_name.rfind("trep::", 0) != 0) return xt::DynamicType_ptr();
  return factory->build_dynamic_type(type_name, id, object);
}

DynamicDecoder::DynamicDecoder(const std::string& type_name) : impl_(std::make_unique<Impl>()) {
  impl_->type = compiled_type(type_name);
  if (!impl_->type) throw std::invalid_argument(fmt::format("type '{}' is not defined in idl/trep.idl", type_name));
  impl_->pubsub = std::make_unique<xt::DynamicPubSubType>(impl_->type);
}

DynamicDecoder::DynamicDecoder(xt::DynamicType_ptr type) : impl_(std::make_unique<Impl>()) {
  impl_->type = resolved(type);
  if (!impl_->type || impl_->type->get_kind() != xt::TK_STRUCTURE)
    throw std::invalid_argument("only structure types can be decoded");
  impl_->pubsub = std::make_unique<xt::DynamicPubSubType>(impl_->type);
}

DynamicDecoder::~DynamicDecoder() = default;

const xt::DynamicType_ptr& DynamicDecoder::type() const { return impl_->type; }

namespace {
xt::DynamicData_ptr deserialize(xt::DynamicPubSubType& pubsub, const xt::DynamicType_ptr& type, const std::uint8_t* data,
                                std::size_t size) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  xt::DynamicData_ptr sample(xt::DynamicDataFactory::get_instance()->create_data(type));
  bool ok = false;
  try {
    ok = pubsub.deserialize(&payload, sample.get());
  } catch (const std::exception&) {
    ok = false;  // Fast CDR throws NotEnoughMemoryException on a short payload
  }
  if (!ok) throw std::runtime_error(fmt::format("payload of {} bytes does not decode as {}", size, type->get_name()));
  return sample;
}
}  // namespace

// Runs a walk over decoded data: DynamicData's getters throw a bare ReturnCode_t for a value the
// type does not define (an enum's), which becomes a one-line error here.
template <class Walk>
void outside_the_type(std::size_t size, const std::string& type_name, Walk&& walk_data) {
  try {
    walk_data();
  } catch (const std::exception&) {
    throw;
  } catch (...) {
    throw std::runtime_error(
        fmt::format("payload of {} bytes does not decode as {}: a value outside the type", size, type_name));
  }
}

void DynamicDecoder::decode(const std::uint8_t* data, std::size_t size, std::vector<Field>& out) const {
  out.clear();
  const xt::DynamicData_ptr sample = deserialize(*impl_->pubsub, impl_->type, data, size);
  outside_the_type(size, impl_->type->get_name(), [&] { walk(sample.get(), impl_->type, "", out); });
}

std::string DynamicDecoder::decode_json(const std::uint8_t* data, std::size_t size) const {
  const xt::DynamicData_ptr sample = deserialize(*impl_->pubsub, impl_->type, data, size);
  std::string text;
  outside_the_type(size, impl_->type->get_name(), [&] { text = walk_json(sample.get(), impl_->type).dump(); });
  return text;
}

std::string describe_type(const xt::DynamicType_ptr& type) {
  std::string out;
  describe(type, "  ", out, 0);
  return out;
}

std::vector<std::uint8_t> encode_yaml(const xt::DynamicType_ptr& declared, const std::string& yaml_text) {
  const xt::DynamicType_ptr type = resolved(declared);
  if (!type || type->get_kind() != xt::TK_STRUCTURE) throw std::invalid_argument("only structure types can be encoded");
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(fmt::format("invalid YAML/JSON: {}", e.msg));
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  xt::DynamicData_ptr sample(xt::DynamicDataFactory::get_instance()->create_data(type));
  fill_struct(sample.get(), type, root, "");
  xt::DynamicPubSubType pubsub(type);
  const std::uint32_t size = pubsub.getSerializedSizeProvider(sample.get())();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size + 4);
  if (!pubsub.serialize(sample.get(), &payload))
    throw std::invalid_argument(fmt::format("the sample does not serialize as {}", type->get_name()));
  return {payload.data, payload.data + payload.length};
}

}  // namespace trep::inspect
