#include "trep/controller/friction_model.hpp"

#include "trep/components/config.hpp"

namespace trep::controller {

FrictionModel load_friction_model(const std::string& path) {
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"viscous_n_m_s_rad", "comment"});
  const config::Node viscous = root["viscous_n_m_s_rad"];
  const auto d = viscous.as_array<3>();
  FrictionModel m;
  m.valid = true;
  m.viscous_n_m_s_rad = Vec3(d[0], d[1], d[2]);
  if ((m.viscous_n_m_s_rad.array() < 0).any()) viscous.fail("must be >= 0");
  return m;
}

}  // namespace trep::controller
