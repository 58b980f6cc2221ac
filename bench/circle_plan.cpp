#include "circle_plan.hpp"

#include <algorithm>
#include <cmath>

namespace trep::bench {

CirclePlan circle_plan(double duration_s) {
  constexpr double kCircleS = 3.0, kHoldS = 1.0;
  CirclePlan plan;
  plan.circles = std::max(1, static_cast<int>(std::ceil(duration_s / kCircleS)));
  plan.duration_s = plan.circles * kCircleS + kHoldS;
  plan.yaml = "name: bench_circles\nsegments:\n";
  for (int i = 0; i < plan.circles; ++i)
    plan.yaml += "  - arc: {centre_offset: [-0.0696268178, -0.0072184656], sweep_deg: 360, duration_s: 3.0}\n";
  plan.yaml += "  - hold: {duration_s: 1.0}\n";
  return plan;
}

}  // namespace trep::bench
