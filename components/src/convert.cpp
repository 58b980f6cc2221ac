#include "trep/components/convert.hpp"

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

}  // namespace trep::convert
