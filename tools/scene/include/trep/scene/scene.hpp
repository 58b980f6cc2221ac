#pragma once
// The robot as 3D scene geometry: the base cart, the three links, the joints and the tip in the
// inertial frame W (the model's plane is W's XY plane, z up; the cart deflects along X). Pure
// functions over the model on fixed-size Eigen types: no DDS, no I/O, no allocation.
// Inputs: the model's link lengths, a state's x_b and q. Outputs: one pose per body, each box
// centred on its body with its long axis along the body's X.
#include <array>

#include "trep/model/model.hpp"

namespace trep::scene {

using Vec3 = Eigen::Vector3d;

// The size of what is drawn (what the model does not say: widths, the cart's footprint).
struct SceneLook {
  Vec3 cart_size_m{0.30, 0.20, 0.04};
  double cart_top_z_m = -0.02;    // the cart's top face (the arm moves at z = 0)
  double link_width_m = 0.025;    // link boxes: length_m x width x width
  double joint_diameter_m = 0.04;
};

// A body's pose in W: position of its centre and a rotation about Z by yaw_rad.
struct BodyPose {
  Vec3 p_W = Vec3::Zero();
  double yaw_rad = 0;
  Vec3 size_m = Vec3::Zero();  // the box's extent along its own X, Y, Z
};

struct RobotPoses {
  BodyPose cart;
  std::array<BodyPose, 3> links;           // link j from joint j to joint j+1 (j+1 = 3: the tip)
  std::array<model::Vec2, 4> joints_W;     // model::joint_positions: joints 1..3 and the tip
};

// The poses of every drawn body for base deflection `base_x_m` and joint angles `q`.
RobotPoses robot_poses(const model::ModelParams& params, const SceneLook& look, double base_x_m, const model::Vec3& q);

// A rotation about Z as a unit quaternion (x, y, z, w) = (0, 0, sin(yaw/2), cos(yaw/2)).
Eigen::Vector4d yaw_quaternion_xyzw(double yaw_rad);

}  // namespace trep::scene
