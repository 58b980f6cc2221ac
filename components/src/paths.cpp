#include "trep/components/paths.hpp"

namespace trep {
std::string source_path(const std::string& relative) { return std::string(TREP_SOURCE_DIR) + "/" + relative; }
}  // namespace trep
