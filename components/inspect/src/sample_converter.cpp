#include "trep/inspect/sample_converter.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeMember.h>
#include <fastrtps/types/MemberDescriptor.h>
#include <fastrtps/types/TypeDescriptor.h>
#include <fmt/format.h>

#include <map>
#include <stdexcept>

#include "cdr_value.hpp"


namespace trep::inspect {

namespace xt = eprosima::fastrtps::types;
using detail::members_of;
using detail::resolved;

namespace {

// How one value of the target type is written from the recorded one (or, with none, as the default).
struct Copy {
  struct Member;
  xt::TypeKind kind = xt::TK_NONE;
  std::size_t bytes = 0;         // scalars: the size on the wire
  std::vector<Member> members;   // structures: the target's members, in its order
  std::vector<Copy> element;     // arrays and sequences: the element's copy (one entry)
  std::uint32_t items = 0;       // arrays: elements in all dimensions
  std::map<std::uint32_t, std::uint32_t> enum_values;  // enums: recorded value -> this build's (same literal)
  std::map<std::uint32_t, std::string> enum_lost;      // enums: recorded literals this build lacks
  std::uint32_t enum_default = 0;                      // enums: the first literal's value
};

struct Copy::Member {
  std::string name;
  int recorded = -1;  // index among the recorded type's members; -1: the target's default
  Copy copy;
};

std::vector<std::uint32_t> dims_of(const xt::DynamicType_ptr& array) {
  std::vector<std::uint32_t> dims;
  for (std::uint32_t i = 0; i < array->get_descriptor()->get_bounds_size(); ++i)
    dims.push_back(array->get_descriptor()->get_bounds(i));
  return dims;
}

std::string kind_text(const xt::DynamicType_ptr& type);

// "double[3]", "sequence<double>", "struct trep::TrajectorySegment", ... for the mismatch messages.
std::string shape_text(const xt::DynamicType_ptr& type) {
  switch (type->get_kind()) {
    case xt::TK_ARRAY: {
      std::string text = kind_text(resolved(type->get_descriptor()->get_element_type()));
      for (std::uint32_t d : dims_of(type)) text += fmt::format("[{}]", d);
      return text;
    }
    case xt::TK_SEQUENCE: return fmt::format("sequence<{}>", kind_text(resolved(type->get_descriptor()->get_element_type())));
    case xt::TK_STRUCTURE: return "struct " + type->get_name();
    case xt::TK_ENUM: return "enum " + type->get_name();
    default: return fmt::format("type kind {}", static_cast<int>(type->get_kind()));
  }
}

std::string kind_text(const xt::DynamicType_ptr& type) {
  switch (type->get_kind()) {
    case xt::TK_BOOLEAN: return "boolean";
    case xt::TK_BYTE: return "octet";
    case xt::TK_CHAR8: return "char";
    case xt::TK_INT16: return "short";
    case xt::TK_UINT16: return "unsigned short";
    case xt::TK_INT32: return "long";
    case xt::TK_UINT32: return "unsigned long";
    case xt::TK_INT64: return "long long";
    case xt::TK_UINT64: return "unsigned long long";
    case xt::TK_FLOAT32: return "float";
    case xt::TK_FLOAT64: return "double";
    case xt::TK_STRING8: return "string";
    default: return shape_text(type);
  }
}

// The size of a scalar on the wire (plain CDR, as Fast DDS 2.9 writes it); 0: not a fixed-size scalar.
std::size_t wire_bytes(xt::TypeKind kind) {
  switch (kind) {
    case xt::TK_BOOLEAN: case xt::TK_BYTE: case xt::TK_CHAR8: return 1;
    case xt::TK_INT16: case xt::TK_UINT16: return 2;
    case xt::TK_INT32: case xt::TK_UINT32: case xt::TK_FLOAT32: case xt::TK_ENUM: return 4;
    case xt::TK_INT64: case xt::TK_UINT64: case xt::TK_FLOAT64: return 8;
    default: return 0;
  }
}

std::vector<std::pair<std::uint32_t, std::string>> literals_of(const xt::DynamicType_ptr& enumeration) {
  std::vector<std::pair<std::uint32_t, std::string>> literals;
  for (const auto& [id, m] : members_of(enumeration)) literals.emplace_back(id, m->get_name());
  return literals;
}

// How a value of `target` is written when nothing is recorded for it: zero, false, empty, the first literal.
std::string plan_default(const xt::DynamicType_ptr& declared, Copy& copy) {
  const xt::DynamicType_ptr target = resolved(declared);
  copy.kind = target->get_kind();
  copy.bytes = wire_bytes(copy.kind);
  switch (copy.kind) {
    case xt::TK_STRUCTURE:
      for (const auto& [id, member] : members_of(target)) {
        copy.members.push_back({member->get_name(), -1, {}});
        const std::string why = plan_default(member->get_descriptor()->get_type(), copy.members.back().copy);
        if (!why.empty()) return why;
      }
      return "";
    case xt::TK_ARRAY:
    case xt::TK_SEQUENCE:
      copy.items = copy.kind == xt::TK_ARRAY ? target->get_descriptor()->get_total_bounds() : 0;
      copy.element.resize(1);
      return plan_default(target->get_descriptor()->get_element_type(), copy.element[0]);
    case xt::TK_ENUM: {
      const auto literals = literals_of(target);
      copy.enum_default = literals.empty() ? 0 : literals.front().first;
      return "";
    }
    case xt::TK_STRING8: return "";
    default: return copy.bytes > 0 ? "" : fmt::format("{} is not supported", kind_text(target));
  }
}

// Plans how a `recorded` value fills a `target` one: "" or why it cannot. Members the target has
// and the recorded type lacks (or has otherwise) go to `unfilled` and are written as defaults;
// `same` turns false unless both lay out their samples alike.
std::string plan(const xt::DynamicType_ptr& recorded_declared, const xt::DynamicType_ptr& target_declared,
                 const std::string& path, Copy& copy, std::vector<std::string>& unfilled, bool& same) {
  const xt::DynamicType_ptr recorded = resolved(recorded_declared), target = resolved(target_declared);
  const std::string mismatch = fmt::format("{} recorded, {} here", kind_text(recorded), kind_text(target));
  if (recorded->get_kind() != target->get_kind()) return mismatch;
  copy.kind = target->get_kind();
  copy.bytes = wire_bytes(copy.kind);
  switch (copy.kind) {
    case xt::TK_STRUCTURE: {
      const auto recorded_members = members_of(recorded), target_members = members_of(target);
      if (recorded_members.size() != target_members.size()) same = false;
      for (std::size_t i = 0; i < target_members.size(); ++i) {
        const xt::DynamicTypeMember* target_member = target_members[i].second;
        const std::string name = target_member->get_name();
        if (i >= recorded_members.size() || recorded_members[i].second->get_name() != name) same = false;
        int found = -1;
        for (std::size_t j = 0; j < recorded_members.size(); ++j)
          if (recorded_members[j].second->get_name() == name) found = static_cast<int>(j);
        Copy::Member member{name, found, {}};
        std::string why = found < 0 ? "not in the recorded type" : "";
        if (found >= 0) {
          Copy member_copy;
          why = plan(recorded_members[found].second->get_descriptor()->get_type(), target_member->get_descriptor()->get_type(),
                     path + name + ".", member_copy, unfilled, same);
          if (why.empty()) member.copy = std::move(member_copy);
        }
        if (!why.empty()) {
          unfilled.push_back(path + name + ": " + why);
          same = false;
          member.recorded = -1;
          const std::string unwritable = plan_default(target_member->get_descriptor()->get_type(), member.copy);
          if (!unwritable.empty()) return unwritable;
        }
        copy.members.push_back(std::move(member));
      }
      return "";
    }
    case xt::TK_ARRAY:
    case xt::TK_SEQUENCE: {
      if (copy.kind == xt::TK_ARRAY && dims_of(recorded) != dims_of(target)) return mismatch;
      copy.items = copy.kind == xt::TK_ARRAY ? target->get_descriptor()->get_total_bounds() : 0;
      copy.element.resize(1);
      const std::string why = plan(recorded->get_descriptor()->get_element_type(),
                                   target->get_descriptor()->get_element_type(), path, copy.element[0], unfilled, same);
      return why.empty() ? "" : mismatch;
    }
    case xt::TK_ENUM: {
      const auto recorded_literals = literals_of(recorded), target_literals = literals_of(target);
      if (recorded_literals != target_literals) same = false;
      for (const auto& [value, name] : recorded_literals) {
        for (const auto& [target_value, target_name] : target_literals)
          if (name == target_name) copy.enum_values[value] = target_value;
        if (copy.enum_values.count(value) == 0) copy.enum_lost[value] = name;
      }
      copy.enum_default = target_literals.empty() ? 0 : target_literals.front().first;
      return "";
    }
    case xt::TK_STRING8: return "";
    default: return copy.bytes > 0 ? "" : fmt::format("{} is not supported", kind_text(target));
  }
}

using eprosima::fastcdr::Cdr;
using detail::CdrValue;

void write_bits(Cdr& cdr, std::size_t bytes, std::uint64_t bits) {
  switch (bytes) {
    case 1: cdr << static_cast<std::uint8_t>(bits); return;
    case 2: cdr << static_cast<std::uint16_t>(bits); return;
    case 4: cdr << static_cast<std::uint32_t>(bits); return;
    default: cdr << bits; return;
  }
}

// Writes `c`'s value from `v` (recorded), or its default when `v` is null.
void write_value(Cdr& cdr, const Copy& c, const CdrValue* v, const std::string& path) {
  switch (c.kind) {
    case xt::TK_STRUCTURE:
      for (const Copy::Member& m : c.members) {
        const CdrValue* recorded = v != nullptr && m.recorded >= 0 ? &v->items.at(static_cast<std::size_t>(m.recorded)) : nullptr;
        write_value(cdr, m.copy, recorded, path.empty() ? m.name : path + "." + m.name);
      }
      return;
    case xt::TK_ARRAY:
      for (std::uint32_t i = 0; i < c.items; ++i)
        write_value(cdr, c.element[0], v != nullptr ? &v->items.at(i) : nullptr, fmt::format("{}[{}]", path, i));
      return;
    case xt::TK_SEQUENCE: {
      const std::uint32_t n = v != nullptr ? static_cast<std::uint32_t>(v->items.size()) : 0;
      cdr << n;
      for (std::uint32_t i = 0; i < n; ++i) write_value(cdr, c.element[0], &v->items[i], fmt::format("{}[{}]", path, i));
      return;
    }
    case xt::TK_STRING8: cdr << (v != nullptr ? v->text : std::string()); return;
    case xt::TK_ENUM: {
      if (v == nullptr) return write_bits(cdr, 4, c.enum_default);
      const auto it = c.enum_values.find(static_cast<std::uint32_t>(v->bits));
      if (it == c.enum_values.end()) {
        const auto lost = c.enum_lost.find(static_cast<std::uint32_t>(v->bits));
        throw std::runtime_error(lost != c.enum_lost.end()
                                     ? fmt::format("{}: this build's enum has no literal {}", path, lost->second)
                                     : fmt::format("{}: {} is outside the recorded enum", path, v->bits));
      }
      return write_bits(cdr, 4, it->second);
    }
    default: write_bits(cdr, c.bytes, v != nullptr ? v->bits : 0); return;
  }
}

}  // namespace

struct SampleConverter::Impl {
  xt::DynamicType_ptr recorded, target;
  Copy copy;
  std::vector<std::string> unfilled;
  bool same = true;
};

SampleConverter::SampleConverter(xt::DynamicType_ptr recorded, xt::DynamicType_ptr target,
                                 const std::vector<std::string>& needed)
    : impl_(std::make_unique<Impl>()) {
  impl_->recorded = resolved(recorded);
  impl_->target = resolved(target);
  if (!impl_->recorded || !impl_->target || impl_->recorded->get_kind() != xt::TK_STRUCTURE ||
      impl_->target->get_kind() != xt::TK_STRUCTURE)
    throw std::invalid_argument("only structure types can be converted");
  const std::string why = plan(impl_->recorded, impl_->target, "", impl_->copy, impl_->unfilled, impl_->same);
  if (!why.empty()) throw std::invalid_argument(fmt::format("{}: {}", impl_->target->get_name(), why));
  for (const std::string& name : needed) {
    bool exists = false;
    for (const auto& [id, member] : members_of(impl_->target)) exists = exists || member->get_name() == name;
    if (!exists)
      throw std::invalid_argument(fmt::format("{}.{}: no such member in this build's type", impl_->target->get_name(), name));
    for (const std::string& entry : impl_->unfilled)
      if (entry.rfind(name, 0) == 0 && (entry[name.size()] == ':' || entry[name.size()] == '.'))
        throw std::invalid_argument(fmt::format("{}.{}", impl_->target->get_name(), entry));
  }
}

SampleConverter::~SampleConverter() = default;

bool SampleConverter::same_layout() const { return impl_->same; }

const std::vector<std::string>& SampleConverter::unfilled() const { return impl_->unfilled; }

std::vector<std::uint8_t> SampleConverter::convert(const std::uint8_t* data, std::size_t size) const {
  const CdrValue sample = detail::read_cdr(impl_->recorded, data, size);
  eprosima::fastcdr::FastBuffer out_buffer;  // grows as needed
  Cdr out(out_buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  out.serialize_encapsulation();
  write_value(out, impl_->copy, &sample, "");
  const auto* begin = reinterpret_cast<const std::uint8_t*>(out_buffer.getBuffer());
  return {begin, begin + out.getSerializedDataLength()};
}

}  // namespace trep::inspect
