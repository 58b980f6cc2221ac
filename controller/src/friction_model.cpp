#include "trep/controller/friction_model.hpp"

#include <fmt/format.h>

#include "trep/components/config.hpp"

namespace trep::controller {

FrictionModel load_friction_model(const std::string& path) {
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"viscous_n_m_s_rad", "comment"});
  const config::Node viscous = root["viscous_n_m_s_rad"];
  const auto d = viscous.as_array_in<3>(0.0, 10.0);  // the model's joint_friction_n_m_s_rad range
  FrictionModel m;
  m.valid = true;
  m.viscous_n_m_s_rad = Vec3(d[0], d[1], d[2]);
  return m;
}

std::string friction_model_yaml(const Vec3& d, const std::string& comment) {
  return fmt::format("# {}\nviscous_n_m_s_rad: [{:.17g}, {:.17g}, {:.17g}]\n", comment, d[0], d[1], d[2]);
}

}  // namespace trep::controller
