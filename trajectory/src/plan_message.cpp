#include "trep/trajectory/plan_message.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>

namespace trep::trajectory {
namespace {

trep::SegmentKind to_kind(SegmentKind k) {
  switch (k) {
    case SegmentKind::Line: return trep::SEGMENT_LINE;
    case SegmentKind::Arc: return trep::SEGMENT_ARC;
    default: return trep::SEGMENT_HOLD;
  }
}

// Empty for a value the IDL does not define (a wire value out of the enum's range).
std::optional<SegmentKind> from_kind(trep::SegmentKind k) {
  switch (k) {
    case trep::SEGMENT_HOLD: return SegmentKind::Hold;
    case trep::SEGMENT_LINE: return SegmentKind::Line;
    case trep::SEGMENT_ARC: return SegmentKind::Arc;
  }
  return std::nullopt;
}

}  // namespace

TrajectoryPlan to_message(const Plan& plan, std::uint64_t plan_id) {
  TrajectoryPlan msg;
  msg.plan_id(plan_id);
  msg.name(plan.name);
  msg.t_origin_s(plan.t_origin_s);
  for (const Segment& s : plan.segments) {
    TrajectorySegment m;
    m.kind(to_kind(s.kind));
    m.t_start_s(s.t_start_s);
    m.duration_s(s.duration_s);
    m.start({s.start.x(), s.start.y()});
    m.end({s.end.x(), s.end.y()});
    m.centre({s.centre.x(), s.centre.y()});
    m.radius_m(s.radius_m);
    m.phi_start_rad(s.phi_start_rad);
    m.sweep_rad(s.sweep_rad);
    msg.segments().push_back(m);
  }
  return msg;
}

Plan from_message(const TrajectoryPlan& msg) {
  Plan plan;
  plan.name = msg.name();
  plan.t_origin_s = msg.t_origin_s();
  if (!std::isfinite(plan.t_origin_s))
    throw std::invalid_argument(fmt::format("trajectory plan '{}': non-finite time origin", plan.name));
  // An empty plan would steer the tip to the origin, on joint 1: nothing to follow.
  if (msg.segments().empty()) throw std::invalid_argument(fmt::format("trajectory plan '{}' has no segments", plan.name));
  double expected_start = msg.segments().empty() ? 0.0 : msg.segments().front().t_start_s();
  for (const TrajectorySegment& m : msg.segments()) {
    const std::optional<SegmentKind> kind = from_kind(m.kind());
    if (!kind)
      throw std::invalid_argument(fmt::format("trajectory plan '{}': segment {} has an unknown kind ({})", plan.name,
                                              plan.segments.size(), static_cast<std::uint32_t>(m.kind())));
    Segment s;
    s.kind = *kind;
    s.t_start_s = m.t_start_s();
    s.duration_s = m.duration_s();
    s.start = {m.start()[0], m.start()[1]};
    s.end = {m.end()[0], m.end()[1]};
    s.centre = {m.centre()[0], m.centre()[1]};
    s.radius_m = m.radius_m();
    s.phi_start_rad = m.phi_start_rad();
    s.sweep_rad = m.sweep_rad();
    const bool finite = std::isfinite(s.t_start_s) && std::isfinite(s.duration_s) && s.start.allFinite() &&
                        s.end.allFinite() && s.centre.allFinite() && std::isfinite(s.radius_m) &&
                        std::isfinite(s.phi_start_rad) && std::isfinite(s.sweep_rad);
    if (!finite || s.duration_s < 0 || std::abs(s.t_start_s - expected_start) > 1e-9)
      throw std::invalid_argument(fmt::format("trajectory plan '{}': segment {} is invalid (non-finite or not contiguous)",
                                              plan.name, plan.segments.size()));
    expected_start = s.t_start_s + s.duration_s;
    plan.segments.push_back(s);
  }
  return plan;
}

}  // namespace trep::trajectory
