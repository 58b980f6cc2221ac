#include "trep/inspect/idl_types.hpp"

#include <fastrtps/types/DynamicType.h>
#include <fastrtps/types/DynamicTypeBuilder.h>
#include <fastrtps/types/DynamicTypeBuilderFactory.h>
#include <fastrtps/types/DynamicTypeBuilderPtr.h>
#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "idl_tree.h"

namespace trep::inspect {

namespace xt = eprosima::fastrtps::types;

namespace {

using Tree = std::unique_ptr<trep_idl_tree, void (*)(trep_idl_tree*)>;

// libcycloneddsidl prints its diagnostics to the C stream stderr only: it is swapped for a memory
// stream while parsing (glibc's stderr is assignable), so they become the exception's message.
Tree parse(const std::string& idl_text) {
  static std::mutex parsing;
  const std::lock_guard<std::mutex> lock(parsing);
  char* messages = nullptr;
  std::size_t size = 0;
  FILE* captured = open_memstream(&messages, &size);
  FILE* const saved = stderr;
  if (captured != nullptr) stderr = captured;
  trep_idl_tree* tree = nullptr;
  const int rc = trep_idl_parse(idl_text.c_str(), &tree);
  if (captured != nullptr) {
    stderr = saved;
    std::fclose(captured);
  }
  std::string text = messages != nullptr ? std::string(messages, size) : "";
  std::free(messages);
  if (rc != 0) {
    const std::string first = text.substr(0, text.find('\n'));
    throw IdlError(first.empty() ? fmt::format("IDL: does not parse (libcycloneddsidl error {})", rc)
                                 : fmt::format("IDL line {}", first));
  }
  return Tree(tree, trep_idl_free);
}

std::string name_of(const void* node) {
  const char* name = trep_idl_name(node);
  return name != nullptr ? name : "";
}

// "trep::PlantState": the names of the enclosing modules, then the node's.
std::string scoped_name(const void* node) {
  std::string name = name_of(node);
  for (const void* p = trep_idl_parent(node); p != nullptr; p = trep_idl_parent(p))
    if (trep_idl_kind_of(p) == TREP_IDL_MODULE) name = name_of(p) + "::" + name;
  return name;
}

const void* find_declaration(const void* first, const std::string& scoped) {
  for (const void* node = first; node != nullptr; node = trep_idl_next(node)) {
    const trep_idl_kind kind = trep_idl_kind_of(node);
    if (kind == TREP_IDL_MODULE) {
      if (const void* found = find_declaration(trep_idl_module_definitions(node), scoped)) return found;
    } else if (trep_idl_name(node) != nullptr && scoped_name(node) == scoped) {
      return node;
    }
  }
  return nullptr;
}

class TypeBuilder {
 public:
  xt::DynamicType_ptr structure(const void* node) {
    const std::string name = scoped_name(node);
    if (const auto it = built_.find(node); it != built_.end()) return it->second;
    if (trep_idl_struct_has_base(node)) throw IdlError(fmt::format("{}: struct inheritance is not supported", name));
    if (!trep_idl_struct_is_final(node))
      throw IdlError(fmt::format("{}: only final structures are supported (appendable and mutable ones encode differently)", name));
    xt::DynamicTypeBuilder_ptr builder(factory_->create_struct_builder());
    xt::MemberId id = 0;
    for (const void* member = trep_idl_struct_members(node); member != nullptr; member = trep_idl_next(member)) {
      for (const void* declarator = trep_idl_member_declarators(member); declarator != nullptr;
           declarator = trep_idl_next(declarator)) {
        const std::string where = name + "." + name_of(declarator);
        if (!trep_idl_member_is_plain(member)) throw IdlError(where + ": @optional and @external members are not supported");
        const xt::DynamicType_ptr type = with_dims(type_of(trep_idl_member_type(member), where), declarator);
        if (builder->add_member(id++, name_of(declarator), type) != xt::ReturnCode_t::RETCODE_OK)
          throw IdlError(where + ": Fast DDS refused the member");
      }
    }
    builder->set_name(name);
    return built_[node] = builder->build();
  }

 private:
  xt::DynamicType_ptr enumeration(const void* node) {
    if (const auto it = built_.find(node); it != built_.end()) return it->second;
    const std::string name = scoped_name(node);
    xt::DynamicTypeBuilder_ptr builder(factory_->create_enum_builder());
    for (const void* e = trep_idl_enumerators(node); e != nullptr; e = trep_idl_next(e))
      if (builder->add_empty_member(trep_idl_enumerator_value(e), name_of(e)) != xt::ReturnCode_t::RETCODE_OK)
        throw IdlError(fmt::format("{}::{}: Fast DDS refused the enumerator", name, name_of(e)));
    builder->set_name(name);
    return built_[node] = builder->build();
  }

  // `where` names the member being built, for the errors.
  xt::DynamicType_ptr type_of(const void* spec, const std::string& where) {
    switch (trep_idl_kind_of(spec)) {
      case TREP_IDL_BASE_TYPE: return base_type(spec, where);
      case TREP_IDL_STRING: return factory_->create_string_type(bound_of(spec));
      case TREP_IDL_SEQUENCE: {
        const xt::DynamicType_ptr element = type_of(trep_idl_sequence_element(spec), where);
        return xt::DynamicTypeBuilder_ptr(factory_->create_sequence_builder(element, bound_of(spec)))->build();
      }
      case TREP_IDL_STRUCT: return structure(spec);
      case TREP_IDL_ENUM: return enumeration(spec);
      case TREP_IDL_TYPEDEF_DECLARATOR: return with_dims(type_of(trep_idl_typedef_type(spec), where), spec);
      default: {
        const std::string name = trep_idl_name(spec) != nullptr ? " " + scoped_name(spec) : "";
        throw IdlError(fmt::format("{}: {}{} is not supported", where, trep_idl_construct(spec), name));
      }
    }
  }

  xt::DynamicType_ptr base_type(const void* spec, const std::string& where) {
    switch (trep_idl_base_of(spec)) {
      case TREP_IDL_BOOL: return factory_->create_bool_type();
      case TREP_IDL_CHAR: return factory_->create_char8_type();
      case TREP_IDL_OCTET: return factory_->create_byte_type();
      case TREP_IDL_INT16: return factory_->create_int16_type();
      case TREP_IDL_UINT16: return factory_->create_uint16_type();
      case TREP_IDL_INT32: return factory_->create_int32_type();
      case TREP_IDL_UINT32: return factory_->create_uint32_type();
      case TREP_IDL_INT64: return factory_->create_int64_type();
      case TREP_IDL_UINT64: return factory_->create_uint64_type();
      case TREP_IDL_FLOAT: return factory_->create_float32_type();
      case TREP_IDL_DOUBLE: return factory_->create_float64_type();
      case TREP_IDL_UNSUPPORTED_BASE: break;
    }
    throw IdlError(fmt::format("{}: {} is not supported", where, trep_idl_base_name(spec)));
  }

  // Fast DDS's "no bound" for strings and sequences is 0, as in the IDL parse tree.
  static std::uint32_t bound_of(const void* spec) { return trep_idl_bound(spec); }

  // The declarator's array dimensions around `element` (a plain declarator: `element` itself).
  xt::DynamicType_ptr with_dims(const xt::DynamicType_ptr& element, const void* declarator) {
    std::vector<std::uint32_t> dims(trep_idl_declarator_dims(declarator, nullptr, 0));
    if (dims.empty()) return element;
    trep_idl_declarator_dims(declarator, dims.data(), dims.size());
    return xt::DynamicTypeBuilder_ptr(factory_->create_array_builder(element, dims))->build();
  }

  xt::DynamicTypeBuilderFactory* factory_ = xt::DynamicTypeBuilderFactory::get_instance();
  std::map<const void*, xt::DynamicType_ptr> built_;
};

}  // namespace

xt::DynamicType_ptr type_from_idl(const std::string& idl_text, const std::string& type_name) {
  const Tree tree = parse(idl_text);
  const void* node = find_declaration(trep_idl_root(tree.get()), type_name);
  if (node == nullptr) throw IdlError(fmt::format("IDL: no type {}", type_name));
  if (trep_idl_kind_of(node) != TREP_IDL_STRUCT)
    throw IdlError(fmt::format("IDL: {} is a {}, not a structure", type_name, trep_idl_construct(node)));
  return TypeBuilder().structure(node);
}

}  // namespace trep::inspect
