#pragma once
// A Fast DDS DynamicType from IDL text, parsed at run time by Cyclone DDS's IDL parser
// (libcycloneddsidl): e.g. the IDL a log carries as its schema, so that a log recorded before an
// IDL change still decodes as what it recorded.
//
// Supported: modules (scoped names trep::X), final structures, enums, typedefs, the integer and
// floating-point types, boolean, char, octet (and uint8, read as octet: the same byte on the wire), strings, sequences and arrays of any of these, and
// structures nested in structures. Anything else (unions, bitmasks, inheritance, @optional,
// appendable or mutable types, wide characters, long double, int8) is an error naming the construct.
#include <fastrtps/types/DynamicTypePtr.h>

#include <stdexcept>
#include <string>

namespace trep::inspect {

// One-line messages: "IDL line 12: ..." for text that does not parse, or the type and member for a
// construct that cannot be a DynamicType ("trep::S.u: union trep::U is not supported").
class IdlError : public std::invalid_argument {
  using invalid_argument::invalid_argument;
};

// The structure `type_name` (scoped, e.g. "trep::PlantState") as `idl_text` defines it, with the
// types it uses. Throws IdlError.
eprosima::fastrtps::types::DynamicType_ptr type_from_idl(const std::string& idl_text, const std::string& type_name);

}  // namespace trep::inspect
