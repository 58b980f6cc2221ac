#pragma once
// One foxglove::SceneUpdate (idl/foxglove/SceneUpdate.idl) per drawn state: the converter between
// the scene geometry (scene.hpp) and Foxglove's schema. Entities, all in frame "world" (W):
//   "robot"     cubes: the cart, links 1..3; spheres: joints 1..3 and the tip;
//               metadata: seq, stamp_s, base_x_m, q1, q2, q3 of the state drawn
//   "tip_path"  a line strip through the tip of the last path_points drawn states
//   "reference" a line strip through the plan's reference (trep/trajectory), once a plan is known
// Every entity's timestamp is the state's plant time stamp_s.
#include <foxglove.h>

#include <cstdint>
#include <deque>
#include <vector>

#include "trep/scene/scene.hpp"
#include "trep/trajectory/trajectory.hpp"

namespace trep::scene {

inline constexpr const char* kWorldFrame = "world";

struct DrawnState {
  std::uint64_t seq = 0;
  double stamp_s = 0;
  double base_x_m = 0;
  model::Vec3 q = model::Vec3::Zero();
};

// The plan's reference x_d at `points` evenly spaced times over the whole plan (t = 0 to its end).
std::vector<model::Vec2> sample_reference(const trajectory::Plan& plan, int points);

// An upper bound of the serialized size of an update with those many tip path and reference points.
std::uint32_t update_bytes_bound(std::size_t path_points, std::size_t reference_points);

// foxglove::Time of a plant time in s (sec, nsec; negative or non-finite: 0).
struct SecNsec {
  std::uint32_t sec = 0, nsec = 0;
};
SecNsec to_foxglove_time(double stamp_s);

// The update is built once (the skeleton) and then filled in place: fastddsgen's default
// constructor of every generated type calls register<File>Types() (42 TypeObject registrations
// under the factory's lock), which made a freshly built update cost ~66 ms on a loaded 2-core VM;
// copies do not call it.
class SceneBuilder {
 public:
  // Throws std::invalid_argument for path_points < 2.
  SceneBuilder(const model::ModelParams& params, const SceneLook& look, std::size_t path_points);
  void set_reference(std::vector<model::Vec2> points) { reference_ = std::move(points); }
  // Adds the state's tip to the path, then writes the whole scene into `out` (in place: `out` keeps
  // its shape from one update to the next).
  void build(const DrawnState& state, foxglove::SceneUpdate& out);
  std::size_t path_size() const { return path_.size(); }

 private:
  model::ModelParams params_;
  SceneLook look_;
  std::size_t path_points_;
  std::deque<model::Vec2> path_;
  std::vector<model::Vec2> reference_;
  foxglove::SceneUpdate skeleton_;  // entities, primitives and colours, no values
  foxglove::Point3 point_;          // copied into the lines as they grow
};

}  // namespace trep::scene
