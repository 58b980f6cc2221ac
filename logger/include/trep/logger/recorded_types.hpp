#pragma once
// A log's types as the log itself describes them: each channel's schema names its type and carries
// the IDL text that defines it (encoding omgidl), parsed at run time, so that a log recorded before
// an IDL change decodes as what it recorded, not as this build's types.
#include <fastrtps/types/DynamicTypePtr.h>

#include <cstdint>
#include <map>

#include "trep/logger/mcap.hpp"

namespace trep::logger {

class RecordedTypes {
 public:
  // The schemas of a scan, as mcap::read_file hands them over.
  void add(const mcap::Schema& schema);
  // The type of `channel`'s messages, built once per schema. Throws std::runtime_error naming the
  // topic for a channel without a schema, a schema that is not omgidl, or IDL text that does not
  // define the schema's type.
  eprosima::fastrtps::types::DynamicType_ptr type_of(const mcap::Channel& channel);

 private:
  std::map<std::uint16_t, mcap::Schema> schemas_;
  std::map<std::uint16_t, eprosima::fastrtps::types::DynamicType_ptr> types_;
};

}  // namespace trep::logger
