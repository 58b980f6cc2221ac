#pragma once
// Converter between trajectory::Plan and the trep::TrajectoryPlan topic type.
#include <trep.h>

#include "trep/trajectory/trajectory.hpp"

namespace trep::trajectory {
TrajectoryPlan to_message(const Plan& plan, std::uint64_t plan_id);
// Throws std::invalid_argument for a plan a controller must not follow (non-finite, gaps).
Plan from_message(const TrajectoryPlan& msg);
}  // namespace trep::trajectory
