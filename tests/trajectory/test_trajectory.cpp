#include <gtest/gtest.h>

#include "../support/test_model.hpp"

#include <cmath>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "trep/components/config.hpp"
#include "trep/trajectory/plan_message.hpp"
#include "trep/trajectory/trajectory.hpp"

using namespace trep;
using trajectory::Vec2;

namespace {
using test_support::trep_model;
Vec2 start_tip() { return model::tip_position(trep_model().params, 0, trep_model().initial_state.q); }

constexpr double kDigitsTolerance_m = 5e-10;  // model.md gives the centre offsets to 1e-10 m
}  // namespace

TEST(Quintic, BoundaryConditions) {
  const auto a = trajectory::quintic(0.0), b = trajectory::quintic(1.0);
  EXPECT_DOUBLE_EQ(a.s, 0.0);
  EXPECT_DOUBLE_EQ(b.s, 1.0);
  EXPECT_DOUBLE_EQ(a.ds, 0.0);
  EXPECT_DOUBLE_EQ(b.ds, 0.0);
  EXPECT_DOUBLE_EQ(a.dds, 0.0);
  EXPECT_NEAR(b.dds, 0.0, 1e-12);
  EXPECT_NEAR(trajectory::quintic(1.25 / 3.0).s, 0.347, 5e-4);
}

TEST(CentreRule, ReproducesModelMdCentres) {
  const model::CircleScenario& circle = trep_model().circle;
  const trajectory::Plan ref = trajectory::circle_scenario(start_tip(), circle, circle.radius_m);
  const Vec2 offset = ref.segments[1].centre - start_tip();
  EXPECT_NEAR(offset.x(), -0.0696268178, kDigitsTolerance_m);
  EXPECT_NEAR(offset.y(), -0.0072184656, kDigitsTolerance_m);
  const trajectory::Plan near = trajectory::circle_scenario(start_tip(), circle, circle.near_singular_radius_m);
  const Vec2 near_offset = near.segments[1].centre - start_tip();
  EXPECT_NEAR(near_offset.x(), -0.0710943910, kDigitsTolerance_m);
  EXPECT_NEAR(near_offset.y(), -0.0076051011, kDigitsTolerance_m);
}

TEST(CircleScenario, StartsAndEndsAtTheTipAndIsSmooth) {
  const model::CircleScenario& circle = trep_model().circle;
  const trajectory::Plan plan = trajectory::circle_scenario(start_tip(), circle, circle.radius_m);
  EXPECT_DOUBLE_EQ(plan.end_time_s(), 4.0);
  EXPECT_LT((trajectory::evaluate(plan, 0.0).x_d - start_tip()).norm(), 1e-15);
  EXPECT_LT((trajectory::evaluate(plan, 3.0).x_d - start_tip()).norm(), 1e-12);
  EXPECT_LT((trajectory::evaluate(plan, 3.5).x_d - start_tip()).norm(), 1e-12);
  EXPECT_EQ(trajectory::evaluate(plan, 3.5).v_d.norm(), 0.0);
  // v_d and a_d are the derivatives of x_d and v_d.
  constexpr double h = 1e-6;
  for (double t = 0.05; t < 3.0; t += 0.1) {
    const auto r = trajectory::evaluate(plan, t);
    const Vec2 dx = (trajectory::evaluate(plan, t + h).x_d - trajectory::evaluate(plan, t - h).x_d) / (2 * h);
    const Vec2 dv = (trajectory::evaluate(plan, t + h).v_d - trajectory::evaluate(plan, t - h).v_d) / (2 * h);
    EXPECT_LT((dx - r.v_d).norm(), 1e-8) << t;
    EXPECT_LT((dv - r.a_d).norm(), 1e-7) << t;
    EXPECT_NEAR((r.x_d - plan.segments[1].centre).norm(), circle.radius_m, 1e-12);
  }
  // The farthest point from joint 1 is reached at 1.25 s.
  double farthest = 0, t_farthest = 0;
  for (double t = 0; t < 3.0; t += 1e-4) {
    const double d = trajectory::evaluate(plan, t).x_d.norm();
    if (d > farthest) farthest = d, t_farthest = t;
  }
  EXPECT_NEAR(t_farthest, 1.25, 2e-4);
}

TEST(Plan, MessageRoundTripIsExact) {
  const trajectory::Plan plan = trajectory::circle_scenario(start_tip(), trep_model().circle, 0.07);
  const trajectory::Plan back = trajectory::from_message(trajectory::to_message(plan, 3));
  ASSERT_EQ(back.segments.size(), plan.segments.size());
  for (double t = 0; t < 4.2; t += 0.01) {
    EXPECT_EQ(trajectory::evaluate(back, t).x_d, trajectory::evaluate(plan, t).x_d);
    EXPECT_EQ(trajectory::evaluate(back, t).a_d, trajectory::evaluate(plan, t).a_d);
  }
  trep::TrajectoryPlan bad = trajectory::to_message(plan, 3);
  bad.segments()[1].duration_s(std::nan(""));
  EXPECT_THROW(trajectory::from_message(bad), std::invalid_argument);
}

namespace {
std::string write_temp(const std::string& text) {
  char name[] = "/tmp/trep_plan_XXXXXX";
  const int fd = mkstemp(name);
  close(fd);
  std::ofstream(name) << text;
  return name;
}
std::string load_error(const std::string& text) {
  const std::string path = write_temp(text);
  std::string msg;
  try {
    trajectory::load_plan(path, Vec2::Zero());
  } catch (const config::ConfigError& e) {
    msg = e.what();
  }
  std::remove(path.c_str());
  return msg;
}
}  // namespace

TEST(Plan, YamlSegmentsChain) {
  const std::string path = write_temp(
      "name: square\nsegments:\n  - line: {to: [0.1, 0.0], duration_s: 1.0}\n"
      "  - arc: {centre_offset: [0.0, 0.05], sweep_deg: 180, duration_s: 2.0}\n  - hold: {duration_s: 0.5}\n");
  const trajectory::Plan plan = trajectory::load_plan(path, Vec2::Zero());
  std::remove(path.c_str());
  EXPECT_EQ(plan.name, "square");
  EXPECT_DOUBLE_EQ(plan.end_time_s(), 3.5);
  EXPECT_LT((trajectory::evaluate(plan, 1.0).x_d - Vec2(0.1, 0)).norm(), 1e-15);
  EXPECT_LT((trajectory::evaluate(plan, 3.0).x_d - Vec2(0.1, 0.1)).norm(), 1e-12);
}

TEST(Plan, YamlErrorsNameTheKey) {
  EXPECT_NE(load_error("segments:\n  - line: {to: [0.1], duration_s: 1}\n").find("segments[0].line.to: expected 2 numbers"),
            std::string::npos);
  EXPECT_NE(load_error("segments:\n  - spiral: {duration_s: 1}\n").find("unknown segment kind 'spiral'"), std::string::npos);
  EXPECT_NE(load_error("segments:\n  - hold: {duration_s: .nan}\n").find("segments[0].hold.duration_s"), std::string::npos);
  EXPECT_NE(load_error("segments:\n  - arc: {centre_offset: [0, 0], sweep_deg: 90, duration_s: 1}\n").find("coincides"),
            std::string::npos);
}
