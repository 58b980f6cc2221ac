#include "trep/scene/scene_message.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace trep::scene {

namespace {

void set_color(foxglove::Color& c, double r, double g, double b, double a = 1.0) {
  c.r(r);
  c.g(g);
  c.b(b);
  c.a(a);
}

void set_pose(foxglove::Pose& pose, const Vec3& p_W, double yaw_rad) {
  pose.position().x(p_W.x());
  pose.position().y(p_W.y());
  pose.position().z(p_W.z());
  const Eigen::Vector4d q = yaw_quaternion_xyzw(yaw_rad);
  pose.orientation().x(q[0]);
  pose.orientation().y(q[1]);
  pose.orientation().z(q[2]);
  pose.orientation().w(q[3]);
}

void set_vector(foxglove::Vector3& out, const Vec3& v) {
  out.x(v.x());
  out.y(v.y());
  out.z(v.z());
}

// The points of `line` from `points` (z = 0), growing it by copies of `proto`.
template <class Points>
void set_points(foxglove::LinePrimitive& line, const Points& points, const foxglove::Point3& proto) {
  line.points().resize(points.size(), proto);
  std::size_t i = 0;
  for (const model::Vec2& p : points) {
    line.points()[i].x(p.x());
    line.points()[i].y(p.y());
    line.points()[i].z(0.0);
    ++i;
  }
}

std::string number(double value) { return fmt::format("{:.17g}", value); }

enum Entity { kRobot, kTipPath, kReference };
constexpr const char* kMetadataKeys[] = {"seq", "stamp_s", "base_x_m", "q1", "q2", "q3"};

}  // namespace

std::vector<model::Vec2> sample_reference(const trajectory::Plan& plan, int points) {
  std::vector<model::Vec2> out;
  if (points < 2) return out;
  const double end = plan.end_time_s();
  out.reserve(static_cast<std::size_t>(points));
  for (int i = 0; i < points; ++i) out.push_back(trajectory::evaluate(plan, end * i / (points - 1)).x_d);
  return out;
}

std::uint32_t update_bytes_bound(std::size_t path_points, std::size_t reference_points) {
  // Entities, cubes, spheres, metadata: ~1.6 kB; a Point3 is 24 bytes.
  return static_cast<std::uint32_t>(4096 + 24 * (path_points + reference_points));
}

SecNsec to_foxglove_time(double stamp_s) {
  SecNsec t;
  if (!std::isfinite(stamp_s) || stamp_s <= 0 || stamp_s >= 4294967295.0) return t;
  const double sec = std::floor(stamp_s);
  auto nsec = static_cast<std::uint64_t>(std::llround((stamp_s - sec) * 1e9));
  auto whole = static_cast<std::uint64_t>(sec);
  if (nsec >= 1'000'000'000u) {
    nsec -= 1'000'000'000u;
    whole += 1;
  }
  t.sec = static_cast<std::uint32_t>(whole);
  t.nsec = static_cast<std::uint32_t>(nsec);
  return t;
}

SceneBuilder::SceneBuilder(const model::ModelParams& params, const SceneLook& look, std::size_t path_points)
    : params_(params), look_(look), path_points_(path_points) {
  if (path_points < 2) throw std::invalid_argument(fmt::format("tip path: at least 2 points, got {}", path_points));
  // Every generated object this builder uses is default-constructed here, once.
  foxglove::SceneEntity entity;
  entity.frame_id(kWorldFrame);
  entity.frame_locked(false);  // lifetime 0: shown until the next update replaces it
  foxglove::SceneEntity robot = entity;
  robot.id("robot");
  foxglove::KeyValuePair kv;
  for (const char* key : kMetadataKeys) {
    kv.key(key);
    robot.metadata().push_back(kv);
  }
  foxglove::CubePrimitive cube;
  set_color(cube.color(), 0.55, 0.57, 0.62);
  robot.cubes().push_back(cube);  // the cart
  set_color(cube.color(), 0.20, 0.45, 0.85);
  for (int j = 0; j < 3; ++j) robot.cubes().push_back(cube);
  foxglove::SpherePrimitive sphere;
  set_vector(sphere.size(), Vec3::Constant(look_.joint_diameter_m));
  set_color(sphere.color(), 0.15, 0.15, 0.18);
  for (int j = 0; j < 3; ++j) robot.spheres().push_back(sphere);
  set_vector(sphere.size(), Vec3::Constant(0.6 * look_.joint_diameter_m));
  set_color(sphere.color(), 0.90, 0.20, 0.15);
  robot.spheres().push_back(sphere);  // the tip
  skeleton_.entities().push_back(robot);

  foxglove::LinePrimitive line;
  line.type(foxglove::LINE_STRIP);
  set_pose(line.pose(), Vec3::Zero(), 0.0);
  line.scale_invariant(false);
  foxglove::SceneEntity path = entity;
  path.id("tip_path");
  line.thickness(0.004);
  set_color(line.color(), 1.0, 0.55, 0.0);
  path.lines().push_back(line);
  skeleton_.entities().push_back(path);
  foxglove::SceneEntity reference = entity;
  reference.id("reference");
  line.thickness(0.002);
  set_color(line.color(), 0.10, 0.75, 0.25, 0.8);
  reference.lines().push_back(line);
  skeleton_.entities().push_back(reference);
}

void SceneBuilder::build(const DrawnState& state, foxglove::SceneUpdate& out) {
  const RobotPoses poses = robot_poses(params_, look_, state.base_x_m, state.q);
  path_.push_back(poses.joints_W[3]);
  while (path_.size() > path_points_) path_.pop_front();

  const std::size_t entities = reference_.empty() ? 2 : 3;  // the reference once a plan is known
  if (out.entities().size() != entities || !out.deletions().empty()) {
    out.deletions().clear();
    out.entities().assign(skeleton_.entities().begin(), skeleton_.entities().begin() + static_cast<long>(entities));
  }
  const SecNsec stamp = to_foxglove_time(state.stamp_s);
  for (foxglove::SceneEntity& e : out.entities()) {
    e.timestamp().sec(stamp.sec);
    e.timestamp().nsec(stamp.nsec);
  }

  foxglove::SceneEntity& robot = out.entities()[kRobot];
  const std::string values[] = {std::to_string(state.seq), number(state.stamp_s), number(state.base_x_m),
                                number(state.q[0]),        number(state.q[1]),     number(state.q[2])};
  for (std::size_t i = 0; i < robot.metadata().size(); ++i) robot.metadata()[i].value(values[i]);
  set_pose(robot.cubes()[0].pose(), poses.cart.p_W, poses.cart.yaw_rad);
  set_vector(robot.cubes()[0].size(), poses.cart.size_m);
  for (int j = 0; j < 3; ++j) {
    set_pose(robot.cubes()[1 + j].pose(), poses.links[j].p_W, poses.links[j].yaw_rad);
    set_vector(robot.cubes()[1 + j].size(), poses.links[j].size_m);
  }
  for (int j = 0; j < 4; ++j) set_pose(robot.spheres()[j].pose(), Vec3(poses.joints_W[j].x(), poses.joints_W[j].y(), 0.0), 0.0);

  set_points(out.entities()[kTipPath].lines()[0], path_, point_);
  if (entities == 3) set_points(out.entities()[kReference].lines()[0], reference_, point_);
}

}  // namespace trep::scene
