#include "trep/composed/container.hpp"

#include <fmt/format.h>

namespace trep::composed {

Outcome container_outcome(const std::vector<ComponentEnd>& ends) {
  for (const ComponentEnd& end : ends) {
    if (!end.error.empty()) return {end.code != 0 ? end.code : 2, fmt::format("{}: error: {}", end.key, end.error)};
    if (end.code != 0) return {end.code, fmt::format("component '{}' failed (exit {})", end.key, end.code)};
    if (end.before_stop && end.key != kRunEnder)
      return {1, fmt::format("component '{}' ended before the run did (exit 0)", end.key)};
  }
  return {};
}

}  // namespace trep::composed
