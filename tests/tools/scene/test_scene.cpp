// The scene geometry (tools/scene) against the joint angles it draws, and the SceneUpdate it
// builds: entities, the seq and plant time it carries, the bounded tip path, and the CDR round trip.
#include <foxglovePubSubTypes.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "../../support/test_model.hpp"
#include "trep/idl/idl_text.hpp"
#include "trep/inspect/decode.hpp"
#include "trep/inspect/idl_types.hpp"
#include "trep/scene/scene.hpp"
#include "trep/scene/scene_message.hpp"

using namespace trep;
using trep::scene::Vec3;

namespace {
constexpr double kTol = 1e-12;

// The joints by hand: link j at the sum of the first j+1 angles, from the cart at (x_b, 0).
std::array<model::Vec2, 4> joints_by_hand(const model::ModelParams& p, double x_b, const model::Vec3& q) {
  std::array<model::Vec2, 4> out;
  out[0] = {x_b, 0.0};
  double theta = 0;
  for (int j = 0; j < 3; ++j) {
    theta += q[j];
    out[j + 1] = out[j] + p.links[j].length_m * model::Vec2(std::cos(theta), std::sin(theta));
  }
  return out;
}

// A link box's two ends along its own X axis, rotated by the quaternion the message carries.
std::pair<Vec3, Vec3> ends_of(const scene::BodyPose& body) {
  const Eigen::Vector4d xyzw = scene::yaw_quaternion_xyzw(body.yaw_rad);
  const Eigen::Quaterniond rotation(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
  const Vec3 half = rotation * Vec3(0.5 * body.size_m.x(), 0, 0);
  return {body.p_W - half, body.p_W + half};
}
}  // namespace

TEST(ScenePoses, StretchedArmLiesAlongXOnTheCart) {
  const model::ModelParams& p = test_support::trep_model().params;
  const scene::RobotPoses poses = scene::robot_poses(p, {}, 0.0, model::Vec3::Zero());
  double x = 0;
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(poses.links[j].p_W.x(), x + 0.5 * p.links[j].length_m, kTol) << "link " << j + 1;
    EXPECT_NEAR(poses.links[j].p_W.y(), 0.0, kTol);
    EXPECT_NEAR(poses.links[j].yaw_rad, 0.0, kTol);
    EXPECT_NEAR(poses.links[j].size_m.x(), p.links[j].length_m, kTol);
    x += p.links[j].length_m;
  }
  EXPECT_NEAR(poses.joints_W[3].x(), p.reach_m(), kTol);
  EXPECT_NEAR(poses.cart.p_W.x(), 0.0, kTol);
  EXPECT_LT(poses.cart.p_W.z() + 0.5 * poses.cart.size_m.z(), 0.0) << "the cart is under the arm's plane";
}

TEST(ScenePoses, LinkPosesFollowTheJointAnglesAndTheBaseDeflection) {
  const model::ModelParams& p = test_support::trep_model().params;
  const model::Vec3 q(0.7, -1.9, 2.3);
  const double x_b = 0.0137;
  const scene::RobotPoses poses = scene::robot_poses(p, {}, x_b, q);
  const auto joints = joints_by_hand(p, x_b, q);
  const double yaw[3] = {q[0], q[0] + q[1], q[0] + q[1] + q[2]};
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(poses.links[j].yaw_rad, yaw[j], kTol) << "link " << j + 1;
    const auto [from, to] = ends_of(poses.links[j]);
    EXPECT_NEAR((from.head<2>() - joints[j]).norm(), 0.0, kTol) << "link " << j + 1 << " starts at joint " << j + 1;
    EXPECT_NEAR((to.head<2>() - joints[j + 1]).norm(), 0.0, kTol) << "link " << j + 1 << " ends at the next joint";
    EXPECT_NEAR((poses.joints_W[j] - joints[j]).norm(), 0.0, kTol);
  }
  EXPECT_NEAR((poses.joints_W[3] - model::tip_position(p, x_b, q)).norm(), 0.0, kTol) << "the model's tip";
  EXPECT_NEAR(poses.cart.p_W.x(), x_b, kTol);
  // The base deflection moves everything along X, and nothing else.
  const scene::RobotPoses still = scene::robot_poses(p, {}, 0.0, q);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR((poses.links[j].p_W - still.links[j].p_W - Vec3(x_b, 0, 0)).norm(), 0.0, kTol);
    EXPECT_NEAR(poses.links[j].yaw_rad, still.links[j].yaw_rad, kTol);
  }
}

TEST(SceneMessage, CarriesTheStateAndBoundsTheTipPath) {
  const model::ModelParams& p = test_support::trep_model().params;
  scene::SceneBuilder builder(p, {}, 3);
  const trajectory::Plan plan = trajectory::checked_circle(test_support::trep_model(), 0.05);
  foxglove::SceneUpdate update;
  builder.build({0, 1.0015, 0.001, model::Vec3(0.0, 0.2, -0.3)}, update);
  ASSERT_EQ(update.entities().size(), 2u) << "no reference before the plan";
  builder.set_reference(scene::sample_reference(plan, 50));
  for (std::uint64_t seq = 1; seq < 5; ++seq)
    builder.build({seq * 20, 0.02 * static_cast<double>(seq) + 1.0015, 0.001, model::Vec3(0.1 * seq, 0.2, -0.3)}, update);
  ASSERT_EQ(update.entities().size(), 3u);
  const foxglove::SceneEntity& robot = update.entities()[0];
  EXPECT_EQ(robot.id(), "robot");
  EXPECT_EQ(robot.frame_id(), "world");
  EXPECT_EQ(robot.timestamp().sec(), 1u);
  EXPECT_EQ(robot.timestamp().nsec(), 81'500'000u);
  ASSERT_GE(robot.metadata().size(), 2u);
  EXPECT_EQ(robot.metadata()[0].key(), "seq");
  EXPECT_EQ(robot.metadata()[0].value(), "80");
  ASSERT_EQ(robot.cubes().size(), 4u);  // the cart, three links
  EXPECT_EQ(robot.spheres().size(), 4u);
  const double yaw = 0.4 + 0.2;
  EXPECT_NEAR(robot.cubes()[2].pose().orientation().z(), std::sin(yaw / 2), kTol);
  EXPECT_NEAR(robot.cubes()[2].pose().orientation().w(), std::cos(yaw / 2), kTol);
  EXPECT_EQ(update.entities()[1].id(), "tip_path");
  ASSERT_EQ(update.entities()[1].lines().size(), 1u);
  EXPECT_EQ(update.entities()[1].lines()[0].points().size(), 3u) << "the last 3 tips only";
  EXPECT_EQ(builder.path_size(), 3u);
  const model::Vec2 tip = model::tip_position(p, 0.001, model::Vec3(0.4, 0.2, -0.3));
  EXPECT_NEAR(update.entities()[1].lines()[0].points()[2].x(), tip.x(), kTol);
  EXPECT_NEAR(update.entities()[1].lines()[0].points()[2].y(), tip.y(), kTol);
  const foxglove::SceneEntity& reference = update.entities()[2];
  EXPECT_EQ(reference.id(), "reference");
  ASSERT_EQ(reference.lines()[0].points().size(), 50u);
  const model::Vec2 start = trajectory::evaluate(plan, 0).x_d;
  EXPECT_NEAR(reference.lines()[0].points()[0].x(), start.x(), kTol);
  EXPECT_NEAR(reference.lines()[0].points()[0].y(), start.y(), kTol);
  EXPECT_THROW(scene::SceneBuilder(p, {}, 1), std::invalid_argument);

  // The generated type support round-trips it (what goes on the wire and into the log).
  foxglove::SceneUpdatePubSubType support;
  EXPECT_EQ(support.getName(), std::string("foxglove::SceneUpdate"));
  eprosima::fastrtps::rtps::SerializedPayload_t payload(support.getSerializedSizeProvider(&update)());
  ASSERT_TRUE(support.serialize(&update, &payload));
  foxglove::SceneUpdate back;
  ASSERT_TRUE(support.deserialize(&payload, &back));
  EXPECT_TRUE(back == update);
  std::printf("scene update with a 3-point tip path and a 50-point reference: %u bytes\n", payload.length);
  EXPECT_LE(payload.length, scene::update_bytes_bound(3, 50));

  // The schema the logger embeds defines the type on its own (no #include), and a decoder built
  // from it at run time (trep-log's) reads the generated code's bytes: the seq in the metadata.
  const std::string schema = trep::idl::schema_text("foxglove::SceneUpdate");
  EXPECT_EQ(schema.find("#include"), std::string::npos);
  EXPECT_EQ(schema, trep::idl::foxglove_idl_text());
  EXPECT_EQ(std::string(trep::idl::schema_text("trep::PlantState")), trep::idl::idl_text());
  const trep::inspect::DynamicDecoder decoder(trep::inspect::type_from_idl(schema, "foxglove::SceneUpdate"));
  std::vector<trep::inspect::Field> fields;
  decoder.decode(payload.data, payload.length, fields);
  bool seq_found = false;
  for (const auto& f : fields) seq_found = seq_found || (f.name.find("metadata") != std::string::npos && f.text == "80");
  EXPECT_TRUE(seq_found) << fields.size() << " fields, first " << (fields.empty() ? "" : fields[0].name);
}

TEST(SceneMessage, PlantTimeAsFoxgloveTime) {
  EXPECT_EQ(scene::to_foxglove_time(0.0).sec, 0u);
  EXPECT_EQ(scene::to_foxglove_time(2.999999999999).sec, 3u);
  EXPECT_EQ(scene::to_foxglove_time(2.999999999999).nsec, 0u);
  EXPECT_EQ(scene::to_foxglove_time(std::nan("")).sec, 0u);
  EXPECT_EQ(scene::to_foxglove_time(-1.0).nsec, 0u);
  EXPECT_EQ(scene::to_foxglove_time(4.25).nsec, 250'000'000u);
}
