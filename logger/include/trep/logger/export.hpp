#pragma once
// trep-log export: one topic of a log as CSV, decoded as the log's own IDL (its schema) defines the type.
#include <ostream>
#include <string>

namespace trep::logger {

// CSV of one topic, a column per field (arrays as q[0], q[1], ...); throws std::invalid_argument
// naming the topics present if `topic` is not, std::runtime_error naming the file and topic if its
// schema or a message does not decode.
void export_csv(const std::string& path, const std::string& topic, std::ostream& out);

}  // namespace trep::logger
