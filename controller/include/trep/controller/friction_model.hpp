#pragma once
// The identified joint friction model pivs_sr's feed-forward uses, as a YAML file:
//   viscous_n_m_s_rad: [d1, d2, d3]   # tau_f = -d .* q' (the plant's friction law)
// It comes from an identification run, never from the plant's own configuration.
#include <string>

#include "trep/controller/laws.hpp"

namespace trep::controller {
// Throws config::ConfigError naming the key (missing, non-finite, negative).
FrictionModel load_friction_model(const std::string& path);
// The file text load_friction_model reads back exactly; `comment` (one line) says where it came from.
std::string friction_model_yaml(const Vec3& viscous_n_m_s_rad, const std::string& comment);
}  // namespace trep::controller
