#pragma once
#include <spdlog/spdlog.h>

#include <string>

namespace trep::log {
// One stderr logger per process, named after it; level from --log-level or TREP_LOG_LEVEL.
void init(const std::string& process_name, const std::string& level = "");
}  // namespace trep::log
