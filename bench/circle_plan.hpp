#pragma once
// The long plan of the real-time benches: full circles of the scenario's size one after the other,
// then the metrics' hold window.
#include <string>

namespace trep::bench {

struct CirclePlan {
  int circles = 0;
  double duration_s = 0;  // circles and hold
  std::string yaml;       // a trep_trajectory --plan file
};

// At least `duration_s` of circles (3 s each), then a 1 s hold.
CirclePlan circle_plan(double duration_s);

}  // namespace trep::bench
