#pragma once
// Tip reference paths in the inertial frame: quintic point-to-point lines, quintic arcs and holds.
// Evaluation is a pure function of (plan, t), t on the plan (from its origin): the controller
// evaluates at the plant's stamp minus the origin, so the reference is the same whatever the
// timing of the processes and wherever the plant's clock starts.
#include <Eigen/Core>

#include <string>
#include <vector>

#include "trep/model/model.hpp"

namespace trep::trajectory {

using model::Vec2;

enum class SegmentKind { Hold, Line, Arc };

struct Segment {
  SegmentKind kind = SegmentKind::Hold;
  double t_start_s = 0;
  double duration_s = 0;
  Vec2 start = Vec2::Zero();
  Vec2 end = Vec2::Zero();       // Line: target; Arc and Hold: where the segment ends
  Vec2 centre = Vec2::Zero();    // Arc
  double radius_m = 0;           // Arc
  double phi_start_rad = 0;      // Arc: angle of start about centre
  double sweep_rad = 0;          // Arc: signed, + counter-clockwise
};

struct Plan {
  std::string name;
  double t_origin_s = 0;          // plant time of the plan's t = 0 (the stamp of the state it was anchored at)
  std::vector<Segment> segments;  // contiguous in time, each starting where the previous ended
  double end_time_s() const;
  double motion_end_s() const;  // the start of the final hold (the end if there is none): where the metrics' hold window starts
};

using Reference = model::TaskReference;

// Quintic time law s(tau), tau in [0,1]: zero rate and acceleration at both ends.
struct QuinticLaw {
  double s, ds, dds;  // per unit tau
};
QuinticLaw quintic(double tau);

// Reference at time t; before the plan: its start, after it: its final point at rest. No allocation.
Reference evaluate(const Plan& plan, double t_s);

// Builders (append at the end of the plan, starting where it ends).
void append_line(Plan& plan, const Vec2& target, double duration_s);
void append_arc(Plan& plan, const Vec2& centre, double sweep_rad, double duration_s);
void append_hold(Plan& plan, double duration_s);
Plan start_at(const std::string& name, const Vec2& start, double t_start_s = 0.0);

// model.md's centre rule: the direction (from the start) of the circle's centre such that the path
// point farthest from `pivot` is reached at `farthest_at_s` of a full counter-clockwise quintic
// circle of `duration_s`. Throws std::runtime_error if no such direction exists.
double centre_direction_for_farthest_at(const Vec2& start, const Vec2& pivot, double radius_m, double duration_s,
                                        double farthest_at_s);

// The scenario: one counter-clockwise circle from `start` by the centre rule, then a hold.
Plan circle_scenario(const Vec2& start, const model::CircleScenario& circle, double radius_m);

// Throws std::invalid_argument unless the whole path stays strictly inside the arm's reach
// (model::ModelParams::reach_m) from joint 1 at rest, the origin: past it no posture tracks it.
void check_reach(const model::ModelParams& params, const Plan& plan);

// The scenario circle of `radius_m` from the model's initial tip, checked by check_reach: what a
// start-up check builds before any DDS. Throws std::invalid_argument saying why; the caller names
// the flag or key the radius came from.
Plan checked_circle(const model::TrepModel& model, double radius_m);

// A plan from YAML: {name, segments: [{line: {to: [x, y], duration_s}}, {arc: {centre: [x, y] |
// centre_offset: [dx, dy], sweep_deg, duration_s}}, {hold: {duration_s}}]}, starting at `start`.
// Throws config::ConfigError naming the key.
Plan load_plan(const std::string& path, const Vec2& start);

}  // namespace trep::trajectory
