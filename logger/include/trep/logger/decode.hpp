#pragma once
// Decodes the CDR payload of a trep type through its XTypes description (the TypeObject generated
// from idl/trep.idl), into flat fields: arrays as q[0], q[1]; nested members as segments[0].kind.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace trep::logger {

struct Field {
  std::string name;
  std::string text;     // the value as CSV text (numbers round-trip exactly)
};

class DynamicDecoder {
 public:
  // Throws std::invalid_argument if `type_name` is not a type of idl/trep.idl.
  explicit DynamicDecoder(const std::string& type_name);
  ~DynamicDecoder();
  // Throws std::runtime_error if the payload does not decode as the type.
  void decode(const std::uint8_t* data, std::size_t size, std::vector<Field>& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trep::logger
