#pragma once
// trep-log export: one topic of a log as CSV, decoded through the type's XTypes description.
#include <ostream>
#include <string>

namespace trep::logger {

// CSV of one topic, a column per field (arrays as q[0], q[1], ...); throws std::invalid_argument
// naming the topics present if `topic` is not.
void export_csv(const std::string& path, const std::string& topic, std::ostream& out);

}  // namespace trep::logger
