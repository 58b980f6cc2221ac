#pragma once
// Samples through their XTypes description, with no code per type: decoding the CDR payload of a
// sample (encapsulation header included) into flat fields (arrays as q[0], q[1]; nested members
// as segments[0].kind) or JSON, encoding one from YAML field values, and describing the type.
// The description is a DynamicType: built from our compiled TypeObjects (idl/trep.idl), from IDL
// text (idl_types.hpp, e.g. a log's schema) or from one a writer announced in discovery. Decoding
// reads the CDR itself, so every value is exactly what was sent (a -0.0 in an array included).
#include <fastrtps/types/DynamicTypePtr.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace trep::inspect {

struct Field {
  std::string name;
  std::string text;     // the value as CSV text (numbers round-trip exactly; booleans 1/0)
};

// The DynamicType of `type_name` from our compiled types (idl/trep.idl); null if it is not one.
eprosima::fastrtps::types::DynamicType_ptr compiled_type(const std::string& type_name);

class DynamicDecoder {
 public:
  // Throws std::invalid_argument if `type_name` is not a type of idl/trep.idl.
  explicit DynamicDecoder(const std::string& type_name);
  // Any structure type, e.g. one learnt from discovery; throws std::invalid_argument if null.
  explicit DynamicDecoder(eprosima::fastrtps::types::DynamicType_ptr type);
  ~DynamicDecoder();
  // Throws std::runtime_error if the payload does not decode as the type.
  void decode(const std::uint8_t* data, std::size_t size, std::vector<Field>& out) const;
  // One JSON object (members in declaration order; numbers as numbers, enums by name).
  std::string decode_json(const std::uint8_t* data, std::size_t size) const;
  const eprosima::fastrtps::types::DynamicType_ptr& type() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The type's structure, one member a line ("  q: double[3]"), nested structures and enum
// literals indented below their member.
std::string describe_type(const eprosima::fastrtps::types::DynamicType_ptr& type);

// The serialized payload (CDR little-endian, encapsulation header included) of one sample whose
// members are given as a YAML (or JSON) mapping; members left out are zero, false or empty. Throws
// std::invalid_argument naming the member for an unknown member, a wrong value or bad YAML.
std::vector<std::uint8_t> encode_yaml(const eprosima::fastrtps::types::DynamicType_ptr& type,
                                      const std::string& yaml_text);

}  // namespace trep::inspect
