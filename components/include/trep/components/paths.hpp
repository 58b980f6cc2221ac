#pragma once
#include <string>

namespace trep {
// Absolute path of a file in the source tree (the default model, QoS and deploy files).
std::string source_path(const std::string& relative);
}  // namespace trep
