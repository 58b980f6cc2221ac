#include "trep/logger/recorded_types.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "trep/inspect/idl_types.hpp"

namespace trep::logger {

void RecordedTypes::add(const mcap::Schema& schema) { schemas_.emplace(schema.id, schema); }

eprosima::fastrtps::types::DynamicType_ptr RecordedTypes::type_of(const mcap::Channel& channel) {
  if (const auto it = types_.find(channel.schema_id); it != types_.end()) return it->second;
  const auto schema = schemas_.find(channel.schema_id);
  if (channel.schema_id == 0 || schema == schemas_.end())
    throw std::runtime_error(fmt::format("{}: the log has no schema for this topic", channel.topic));
  const mcap::Schema& s = schema->second;
  if (s.encoding != "omgidl")
    throw std::runtime_error(fmt::format("{}: schema '{}' has encoding '{}', not omgidl", channel.topic, s.name, s.encoding));
  try {
    return types_[channel.schema_id] = inspect::type_from_idl(s.data, s.name);
  } catch (const inspect::IdlError& e) {
    throw std::runtime_error(fmt::format("{}: the log's IDL for {}: {}", channel.topic, s.name, e.what()));
  }
}

}  // namespace trep::logger
