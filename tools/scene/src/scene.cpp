#include "trep/scene/scene.hpp"

#include <cmath>

namespace trep::scene {

RobotPoses robot_poses(const model::ModelParams& params, const SceneLook& look, double base_x_m, const model::Vec3& q) {
  RobotPoses out;
  out.joints_W = model::joint_positions(params, base_x_m, q);
  out.cart.p_W = Vec3(base_x_m, 0.0, look.cart_top_z_m - 0.5 * look.cart_size_m.z());
  out.cart.yaw_rad = 0;
  out.cart.size_m = look.cart_size_m;
  const model::Vec3 theta = model::absolute_angles(q);
  for (int j = 0; j < 3; ++j) {
    BodyPose& link = out.links[j];
    const model::Vec2 centre = 0.5 * (out.joints_W[j] + out.joints_W[j + 1]);
    link.p_W = Vec3(centre.x(), centre.y(), 0.0);
    link.yaw_rad = theta[j];
    link.size_m = Vec3(params.links[j].length_m, look.link_width_m, look.link_width_m);
  }
  return out;
}

Eigen::Vector4d yaw_quaternion_xyzw(double yaw_rad) {
  return {0.0, 0.0, std::sin(0.5 * yaw_rad), std::cos(0.5 * yaw_rad)};
}

}  // namespace trep::scene
