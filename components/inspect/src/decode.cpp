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
#include <foxgloveTypeObject.h>
#include <trepTypeObject.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "cdr_value.hpp"

namespace trep::inspect {

namespace xt = eprosima::fastrtps::types;
using detail::CdrValue;
using detail::members_of;
using detail::resolved;
using json = nlohmann::ordered_json;  // members in declaration order

struct DynamicDecoder::Impl {
  xt::DynamicType_ptr type;
};

namespace {

std::string number(double v) { return fmt::format("{:.17g}", v); }

// Thrown by a walk for an enum value the type has no literal for; becomes a one-line error.
struct OutsideTheType {};

std::string enum_literal(const CdrValue& v, const xt::DynamicType_ptr& type) {
  for (const auto& [id, member] : members_of(type))
    if (id == v.bits) return member->get_name();
  throw OutsideTheType{};
}

// The scalar's bits as the type T of the same size (a double bit for bit, an int16 with its sign).
template <class T, class Bits>
T as(const CdrValue& v) {
  const Bits bits = static_cast<Bits>(v.bits);
  T value;
  static_assert(sizeof value == sizeof bits);
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

std::string scalar(const CdrValue& v, const xt::DynamicType_ptr& type) {
  switch (type->get_kind()) {
    case xt::TK_FLOAT64: return number(as<double, std::uint64_t>(v));
    case xt::TK_FLOAT32: return number(as<float, std::uint32_t>(v));
    case xt::TK_UINT64: return std::to_string(v.bits);
    case xt::TK_INT64: return std::to_string(as<std::int64_t, std::uint64_t>(v));
    case xt::TK_UINT32: return std::to_string(as<std::uint32_t, std::uint32_t>(v));
    case xt::TK_INT32: return std::to_string(as<std::int32_t, std::uint32_t>(v));
    case xt::TK_UINT16: return std::to_string(as<std::uint16_t, std::uint16_t>(v));
    case xt::TK_INT16: return std::to_string(as<std::int16_t, std::uint16_t>(v));
    case xt::TK_BYTE: return std::to_string(v.bits);
    case xt::TK_CHAR8: return std::string(1, as<char, std::uint8_t>(v));
    case xt::TK_BOOLEAN: return v.bits != 0 ? "1" : "0";
    case xt::TK_STRING8: return v.text;
    case xt::TK_ENUM: return enum_literal(v, type);
    default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(type->get_kind())));
  }
}

json scalar_json(const CdrValue& v, const xt::DynamicType_ptr& type) {
  switch (type->get_kind()) {
    case xt::TK_FLOAT64: {
      const double d = as<double, std::uint64_t>(v);
      return std::isfinite(d) ? json(d) : json(number(d));  // JSON has no NaN or infinity
    }
    case xt::TK_FLOAT32: {
      const double d = as<float, std::uint32_t>(v);
      return std::isfinite(d) ? json(d) : json(number(d));
    }
    case xt::TK_UINT64: return v.bits;
    case xt::TK_INT64: return as<std::int64_t, std::uint64_t>(v);
    case xt::TK_UINT32: return as<std::uint32_t, std::uint32_t>(v);
    case xt::TK_INT32: return as<std::int32_t, std::uint32_t>(v);
    case xt::TK_UINT16: return as<std::uint16_t, std::uint16_t>(v);
    case xt::TK_INT16: return as<std::int16_t, std::uint16_t>(v);
    case xt::TK_BYTE: return v.bits;
    case xt::TK_CHAR8: return std::string(1, as<char, std::uint8_t>(v));
    case xt::TK_BOOLEAN: return v.bits != 0;
    case xt::TK_STRING8: return v.text;
    case xt::TK_ENUM: return enum_literal(v, type);
    default: throw std::runtime_error(fmt::format("unsupported member kind {}", static_cast<int>(type->get_kind())));
  }
}

void walk(const CdrValue& v, const xt::DynamicType_ptr& type, const std::string& prefix, std::vector<Field>& out);

void walk_value(const CdrValue& v, const xt::DynamicType_ptr& declared, const std::string& name, std::vector<Field>& out) {
  const xt::DynamicType_ptr type = resolved(declared);
  const xt::TypeKind kind = type->get_kind();
  if (kind == xt::TK_STRUCTURE) {
    walk(v, type, name + ".", out);
  } else if (kind == xt::TK_ARRAY || kind == xt::TK_SEQUENCE) {
    const xt::DynamicType_ptr element = type->get_descriptor()->get_element_type();
    for (std::size_t i = 0; i < v.items.size(); ++i) walk_value(v.items[i], element, fmt::format("{}[{}]", name, i), out);
  } else {
    out.push_back({name, scalar(v, type)});
  }
}

void walk(const CdrValue& v, const xt::DynamicType_ptr& type, const std::string& prefix, std::vector<Field>& out) {
  const auto members = members_of(type);
  for (std::size_t i = 0; i < members.size(); ++i)
    walk_value(v.items.at(i), members[i].second->get_descriptor()->get_type(), prefix + members[i].second->get_name(), out);
}

json walk_json(const CdrValue& v, const xt::DynamicType_ptr& type);

json walk_value_json(const CdrValue& v, const xt::DynamicType_ptr& declared) {
  const xt::DynamicType_ptr type = resolved(declared);
  const xt::TypeKind kind = type->get_kind();
  if (kind == xt::TK_STRUCTURE) return walk_json(v, type);
  if (kind == xt::TK_ARRAY || kind == xt::TK_SEQUENCE) {
    const xt::DynamicType_ptr element = type->get_descriptor()->get_element_type();
    json value = json::array();
    for (const CdrValue& item : v.items) value.push_back(walk_value_json(item, element));
    return value;
  }
  return scalar_json(v, type);
}

json walk_json(const CdrValue& v, const xt::DynamicType_ptr& type) {
  json object = json::object();
  const auto members = members_of(type);
  for (std::size_t i = 0; i < members.size(); ++i)
    object[members[i].second->get_name()] = walk_value_json(v.items.at(i), members[i].second->get_descriptor()->get_type());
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
  std::call_once(registered, [] {
    registertrepTypes();
    registerfoxgloveTypes();
  });
  auto* factory = xt::TypeObjectFactory::get_instance();
  const xt::TypeIdentifier* id = factory->get_type_identifier(type_name, true);
  const xt::TypeObject* object = factory->get_type_object(type_name, true);
  if (id == nullptr || object == nullptr) return xt::DynamicType_ptr();
  // Only the types of our IDL (trep.idl, idl/foxglove/): the factory also holds what discovery added.
  if (type_name.rfind("trep::", 0) != 0 && type_name.rfind("foxglove::", 0) != 0) return xt::DynamicType_ptr();
  return factory->build_dynamic_type(type_name, id, object);
}

DynamicDecoder::DynamicDecoder(const std::string& type_name) : impl_(std::make_unique<Impl>()) {
  impl_->type = compiled_type(type_name);
  if (!impl_->type) throw std::invalid_argument(fmt::format("type '{}' is not defined in idl/trep.idl", type_name));
}

DynamicDecoder::DynamicDecoder(xt::DynamicType_ptr type) : impl_(std::make_unique<Impl>()) {
  impl_->type = resolved(type);
  if (!impl_->type || impl_->type->get_kind() != xt::TK_STRUCTURE)
    throw std::invalid_argument("only structure types can be decoded");
}

DynamicDecoder::~DynamicDecoder() = default;

const xt::DynamicType_ptr& DynamicDecoder::type() const { return impl_->type; }

// Runs a walk over a decoded sample: an enum value the type has no literal for becomes a one-line error.
template <class Walk>
void outside_the_type(std::size_t size, const std::string& type_name, Walk&& walk_sample) {
  try {
    walk_sample();
  } catch (const OutsideTheType&) {
    throw std::runtime_error(
        fmt::format("payload of {} bytes does not decode as {}: a value outside the type", size, type_name));
  }
}

void DynamicDecoder::decode(const std::uint8_t* data, std::size_t size, std::vector<Field>& out) const {
  out.clear();
  const CdrValue sample = detail::read_cdr(impl_->type, data, size);
  outside_the_type(size, impl_->type->get_name(), [&] { walk(sample, impl_->type, "", out); });
}

std::string DynamicDecoder::decode_json(const std::uint8_t* data, std::size_t size) const {
  const CdrValue sample = detail::read_cdr(impl_->type, data, size);
  std::string text;
  outside_the_type(size, impl_->type->get_name(), [&] { text = walk_json(sample, impl_->type).dump(); });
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
