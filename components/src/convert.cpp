#include "trep/components/convert.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace trep::convert {

model::RobotState to_robot_state(const PlantState& msg) {
  model::RobotState s;
  s.base_x_m = msg.base_x_m();
  s.base_dx_m_s = msg.base_dx_m_s();
  s.q = to_vec3(msg.q());
  s.dq = to_vec3(msg.dq());
  return s;
}

void fill_plant_state(const model::RobotState& state, PlantState& msg) {
  msg.base_x_m(state.base_x_m);
  msg.base_dx_m_s(state.base_dx_m_s);
  msg.q(to_array(state.q));
  msg.dq(to_array(state.dq));
}

bool all_finite(const PlantState& msg) {
  auto finite = [](const auto& values) {
    return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
  };
  const std::array<double, 4> scalars = {msg.stamp_s(), msg.base_x_m(), msg.base_dx_m_s(), msg.base_ddx_m_s2()};
  return finite(scalars) && finite(msg.q()) && finite(msg.dq()) && finite(msg.ddq()) && finite(msg.tau_applied());
}

double plan_end_stamp_s(const TrajectoryPlan& plan) {
  if (plan.segments().empty()) throw std::invalid_argument(fmt::format("trajectory plan '{}' has no segments", plan.name()));
  const TrajectorySegment& last = plan.segments().back();
  const double end = plan.t_origin_s() + last.t_start_s() + last.duration_s();
  if (!std::isfinite(end)) throw std::invalid_argument(fmt::format("trajectory plan '{}' has no finite end", plan.name()));
  return end;
}

std::uint64_t plan_periods(const TrajectoryPlan& plan, double period_s) {
  const double length_s = plan_end_stamp_s(plan) - plan.t_origin_s();
  return length_s > 0 ? static_cast<std::uint64_t>(std::llround(length_s / period_s)) : 0;
}

}  // namespace trep::convert
