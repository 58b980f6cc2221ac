#pragma once
// One converter per IDL type, between the DDS samples and the Eigen structs the libraries use.
#include <trep.h>

#include "trep/model/model.hpp"

namespace trep::convert {

inline model::Vec3 to_vec3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }
inline model::Vec2 to_vec2(const std::array<double, 2>& a) { return {a[0], a[1]}; }
inline std::array<double, 3> to_array(const model::Vec3& v) { return {v[0], v[1], v[2]}; }
inline std::array<double, 2> to_array(const model::Vec2& v) { return {v[0], v[1]}; }

model::RobotState to_robot_state(const PlantState& msg);
void fill_plant_state(const model::RobotState& state, PlantState& msg);
// Every number of the state is finite: a reader acts on nothing else (a NaN anchors no plan and
// answers with no command).
bool all_finite(const PlantState& msg);

// The plant time at which a plan ends (its origin plus the end of its last segment): where the
// plant ends the run and the launcher stops counting. Throws std::invalid_argument on an empty
// or non-finite plan.
double plan_end_stamp_s(const TrajectoryPlan& plan);
// Control periods from the plan's origin to its end.
std::uint64_t plan_periods(const TrajectoryPlan& plan, double period_s);

}  // namespace trep::convert
