#include "trep/trajectory/trajectory.hpp"

#include <fmt/format.h>

#include <algorithm>

#include <cmath>
#include <stdexcept>

#include "trep/components/config.hpp"

namespace trep::trajectory {
namespace {

Vec2 unit(double a) { return {std::cos(a), std::sin(a)}; }
Vec2 unit_perp(double a) { return {-std::sin(a), std::cos(a)}; }

double wrap_pi(double a) { return std::remainder(a, 2 * M_PI); }

Reference evaluate_segment(const Segment& seg, double t_s) {
  Reference r;
  if (seg.kind == SegmentKind::Hold || seg.duration_s <= 0) {
    r.x_d = seg.end;
    return r;
  }
  const double tau = std::clamp((t_s - seg.t_start_s) / seg.duration_s, 0.0, 1.0);
  const QuinticLaw law = quintic(tau);
  const double T = seg.duration_s;
  if (seg.kind == SegmentKind::Line) {
    const Vec2 d = seg.end - seg.start;
    r.x_d = seg.start + law.s * d;
    r.v_d = (law.ds / T) * d;
    r.a_d = (law.dds / (T * T)) * d;
    return r;
  }
  const double phi = seg.phi_start_rad + seg.sweep_rad * law.s;
  const double dphi = seg.sweep_rad * law.ds / T;
  const double ddphi = seg.sweep_rad * law.dds / (T * T);
  r.x_d = seg.centre + seg.radius_m * unit(phi);
  r.v_d = seg.radius_m * dphi * unit_perp(phi);
  r.a_d = seg.radius_m * (ddphi * unit_perp(phi) - dphi * dphi * unit(phi));
  return r;
}

Segment& append(Plan& plan, SegmentKind kind, double duration_s) {
  if (plan.segments.empty()) throw std::logic_error("plan has no start point");
  if (!(duration_s >= 0) || !std::isfinite(duration_s))
    throw std::invalid_argument(fmt::format("segment duration must be finite and >= 0, got {}", duration_s));
  const Segment& last = plan.segments.back();
  Segment seg;
  seg.kind = kind;
  seg.t_start_s = last.t_start_s + last.duration_s;
  seg.duration_s = duration_s;
  seg.start = last.end;
  seg.end = last.end;
  plan.segments.push_back(seg);
  return plan.segments.back();
}

}  // namespace

double Plan::end_time_s() const {
  return segments.empty() ? 0.0 : segments.back().t_start_s + segments.back().duration_s;
}

double Plan::motion_end_s() const {
  if (segments.empty()) return 0.0;
  const Segment& last = segments.back();
  return last.kind == SegmentKind::Hold ? last.t_start_s : end_time_s();
}

QuinticLaw quintic(double tau) {
  const double t2 = tau * tau, t3 = t2 * tau;
  return {t3 * (10 - 15 * tau + 6 * t2), 30 * t2 * (1 - 2 * tau + t2), 60 * tau * (1 - 3 * tau + 2 * t2)};
}

Reference evaluate(const Plan& plan, double t_s) {
  if (plan.segments.empty()) return {};
  for (const Segment& seg : plan.segments)
    if (t_s < seg.t_start_s + seg.duration_s) return evaluate_segment(seg, std::max(t_s, seg.t_start_s));
  Reference r;
  r.x_d = plan.segments.back().end;
  return r;
}

Plan start_at(const std::string& name, const Vec2& start, double t_start_s) {
  Plan plan;
  plan.name = name;
  Segment seg;
  seg.kind = SegmentKind::Hold;
  seg.t_start_s = t_start_s;
  seg.start = seg.end = start;
  plan.segments.push_back(seg);  // zero-length anchor: where and when the plan starts
  return plan;
}

void append_line(Plan& plan, const Vec2& target, double duration_s) {
  Segment& seg = append(plan, SegmentKind::Line, duration_s);
  seg.end = target;
}

void append_arc(Plan& plan, const Vec2& centre, double sweep_rad, double duration_s) {
  Segment& seg = append(plan, SegmentKind::Arc, duration_s);
  const Vec2 offset = seg.start - centre;
  seg.centre = centre;
  seg.radius_m = offset.norm();
  if (!(seg.radius_m > 0)) throw std::invalid_argument("arc centre coincides with its start point");
  seg.phi_start_rad = std::atan2(offset.y(), offset.x());
  seg.sweep_rad = sweep_rad;
  seg.end = centre + seg.radius_m * unit(seg.phi_start_rad + sweep_rad);
}

void append_hold(Plan& plan, double duration_s) { append(plan, SegmentKind::Hold, duration_s); }

double centre_direction_for_farthest_at(const Vec2& start, const Vec2& pivot, double radius_m, double duration_s,
                                        double farthest_at_s) {
  const double s_far = quintic(farthest_at_s / duration_s).s;
  // Mismatch between the path angle at farthest_at_s and the angle of the farthest point.
  auto mismatch = [&](double alpha) {
    const Vec2 centre = start + radius_m * unit(alpha);
    const Vec2 rel = centre - pivot;
    const double phi_at = alpha + M_PI + 2 * M_PI * s_far;
    return wrap_pi(phi_at - std::atan2(rel.y(), rel.x()));
  };
  constexpr int kScan = 3600;
  for (int i = 0; i < kScan; ++i) {
    double a = 2 * M_PI * i / kScan, b = 2 * M_PI * (i + 1) / kScan;
    double fa = mismatch(a), fb = mismatch(b);
    // A real root, not the jump of the wrapped angle at +-pi.
    if (fa == 0) return a;
    if (fa * fb > 0 || std::abs(fa - fb) > M_PI) continue;
    for (int it = 0; it < 200 && b - a > 1e-15; ++it) {
      const double m = 0.5 * (a + b), fm = mismatch(m);
      if (fa * fm <= 0) {
        b = m;
      } else {
        a = m;
        fa = fm;
      }
    }
    return 0.5 * (a + b);
  }
  throw std::runtime_error("no circle centre direction satisfies the farthest-point rule");
}

Plan circle_scenario(const Vec2& start, const model::CircleScenario& circle, double radius_m) {
  const double alpha =
      centre_direction_for_farthest_at(start, Vec2::Zero(), radius_m, circle.duration_s, circle.farthest_at_s);
  Plan plan = start_at(fmt::format("circle_r{:.4f}", radius_m), start);
  append_arc(plan, start + radius_m * unit(alpha), 2 * M_PI, circle.duration_s);
  append_hold(plan, circle.hold_s);
  return plan;
}

void check_reach(const model::ModelParams& params, const Plan& plan) {
  double farthest_m = 0;
  for (const Segment& s : plan.segments) {
    const double seg_m = s.kind == SegmentKind::Arc ? s.centre.norm() + s.radius_m : std::max(s.start.norm(), s.end.norm());
    farthest_m = std::max(farthest_m, seg_m);
  }
  if (!(farthest_m < params.reach_m()))
    throw std::invalid_argument(fmt::format("the path reaches {:.4g} m from joint 1, beyond the arm's reach of {:.4g} m",
                                            farthest_m, params.reach_m()));
}

Plan checked_circle(const model::TrepModel& model, double radius_m) {
  const Vec2 start = model::tip_position(model.params, model.initial_state.base_x_m, model.initial_state.q);
  try {
    Plan plan = circle_scenario(start, model.circle, radius_m);
    check_reach(model.params, plan);
    return plan;
  } catch (const std::exception& e) {
    throw std::invalid_argument(fmt::format("a circle of radius {} m from the initial tip: {}", radius_m, e.what()));
  }
}

Plan load_plan(const std::string& path, const Vec2& start) {
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"name", "segments"});
  Plan plan = start_at(root.get_string("name", "plan"), start);
  const config::Node segments = root["segments"];
  if (!segments.is_sequence() || segments.size() == 0) segments.fail("expected a non-empty list of segments");
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const config::Node entry = segments.at(i);
    if (!entry.is_map() || entry.keys().size() != 1) entry.fail("expected one of line, arc, hold");
    const std::string kind = entry.keys().front();
    const config::Node seg = entry[kind];
    const double duration = seg["duration_s"].as_nonnegative();
    if (kind == "line") {
      seg.expect_only({"to", "duration_s"});
      const auto to = seg["to"].as_array<2>();
      append_line(plan, Vec2(to[0], to[1]), duration);
    } else if (kind == "arc") {
      seg.expect_only({"centre", "centre_offset", "sweep_deg", "duration_s"});
      Vec2 centre;
      if (seg.has("centre")) {
        const auto c = seg["centre"].as_array<2>();
        centre = Vec2(c[0], c[1]);
      } else {
        const auto c = seg["centre_offset"].as_array<2>();
        centre = plan.segments.back().end + Vec2(c[0], c[1]);
      }
      if ((centre - plan.segments.back().end).norm() < 1e-9) seg.fail("arc centre coincides with its start point");
      append_arc(plan, centre, seg["sweep_deg"].as_double() * M_PI / 180.0, duration);
    } else if (kind == "hold") {
      seg.expect_only({"duration_s"});
      append_hold(plan, duration);
    } else {
      entry.fail(fmt::format("unknown segment kind '{}' (expected line, arc or hold)", kind));
    }
  }
  return plan;
}

}  // namespace trep::trajectory
