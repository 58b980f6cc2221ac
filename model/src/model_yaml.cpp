#include <fmt/format.h>

#include <cmath>

#include "trep/components/command_line.hpp"
#include "trep/components/config.hpp"
#include "trep/model/model.hpp"

namespace trep::model {
namespace {

Vec3 vec3(const config::Node& n, double min, double max) {
  const auto a = n.as_array_in<3>(min, max);
  return {a[0], a[1], a[2]};
}

Vec3 deg_to_rad(const Vec3& deg) { return deg * (M_PI / 180.0); }

}  // namespace

TrepModel load_model(const std::string& path) {
  // The ranges are physical plausibility for a table-top arm on a cart, in the units of each key
  // (model/trep_r.yaml documents them beside the keys); a value outside names its key.
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"links", "base", "joint_friction_n_m_s_rad", "limits", "initial_state", "scenario",
                    "controller", "controller_velocity", "velocity_servo", "controller_scvs", "controller_pivs_sr"});
  TrepModel m;
  const config::Node links = root["links"];
  if (!links.is_sequence() || links.size() != 3) links.fail("expected a list of 3 links");
  for (std::size_t i = 0; i < 3; ++i) {
    const config::Node l = links.at(i);
    l.expect_only({"length_m", "bar_mass_kg", "end_mass_kg"});
    m.params.links[i] = fold_link(l["length_m"].as_in(0.01, 2.0), l["bar_mass_kg"].as_in(0.01, 50.0),
                                  l["end_mass_kg"].as_in(0.0, 50.0));
  }
  const config::Node base = root["base"];
  base.expect_only({"cart_mass_kg", "stiffness_n_m", "damping_n_s_m"});
  m.params.cart_mass_kg = base["cart_mass_kg"].as_in(0.1, 500.0);
  m.params.base_stiffness_n_m = base["stiffness_n_m"].as_in(1.0, 1e7);
  m.params.base_damping_n_s_m = base["damping_n_s_m"].as_in(0.0, 1e5);
  m.params.joint_friction_n_m_s = vec3(root["joint_friction_n_m_s_rad"], 0.0, 10.0);

  const config::Node limits = root["limits"];
  limits.expect_only({"tau_nm", "dq_rad_s", "q_min_deg", "q_max_deg"});
  m.params.limits.tau_nm = vec3(limits["tau_nm"], 1e-3, 1000.0);
  m.params.limits.dq_rad_s = vec3(limits["dq_rad_s"], 1e-3, 100.0);
  m.params.limits.q_min_rad = deg_to_rad(vec3(limits["q_min_deg"], -360.0, 360.0));
  m.params.limits.q_max_rad = deg_to_rad(vec3(limits["q_max_deg"], -360.0, 360.0));
  if ((m.params.limits.q_min_rad.array() >= m.params.limits.q_max_rad.array()).any())
    limits["q_max_deg"].fail("must exceed q_min_deg");

  const config::Node init = root["initial_state"];
  init.expect_only({"q_deg", "dq_rad_s", "base_x_m", "base_dx_m_s"});
  m.initial_state.q = deg_to_rad(vec3(init["q_deg"], -360.0, 360.0));
  for (int j = 0; j < 3; ++j) {
    if (m.initial_state.q[j] < m.params.limits.q_min_rad[j] || m.initial_state.q[j] > m.params.limits.q_max_rad[j])
      init["q_deg"].at(j).fail(fmt::format("{:g} deg is outside joint {}'s limits [{:g}, {:g}] deg (limits.q_min_deg, "
                                           "limits.q_max_deg)",
                                           m.initial_state.q[j] * 180.0 / M_PI, j + 1,
                                           m.params.limits.q_min_rad[j] * 180.0 / M_PI,
                                           m.params.limits.q_max_rad[j] * 180.0 / M_PI));
  }
  m.initial_state.dq = vec3(init["dq_rad_s"], -100.0, 100.0);
  for (int j = 0; j < 3; ++j)
    if (std::abs(m.initial_state.dq[j]) > m.params.limits.dq_rad_s[j])
      init["dq_rad_s"].at(j).fail(fmt::format("exceeds joint {}'s rate limit {:g} rad/s (limits.dq_rad_s)", j + 1,
                                              m.params.limits.dq_rad_s[j]));
  m.initial_state.base_x_m = init["base_x_m"].as_in(-kMaxBaseDeflectionM, kMaxBaseDeflectionM);
  m.initial_state.base_dx_m_s = init["base_dx_m_s"].as_in(-1.0, 1.0);

  const config::Node scenario = root["scenario"];
  scenario.expect_only({"control_period_s", "circle", "near_singular_radius_m"});
  m.control_period_s = scenario["control_period_s"].as_in(1e-4, 0.1);
  const config::Node circle = scenario["circle"];
  circle.expect_only({"radius_m", "duration_s", "hold_s", "farthest_at_s"});
  // The radius is checked against the arm's reach where the circle is built (trajectory).
  m.circle.radius_m = circle["radius_m"].as_in(kMinRadiusM, kMaxRadiusM);
  m.circle.duration_s = circle["duration_s"].as_in(0.1, 600.0);
  m.circle.hold_s = circle["hold_s"].as_in(0.0, 600.0);
  m.circle.farthest_at_s = circle["farthest_at_s"].as_positive();
  if (m.circle.farthest_at_s >= m.circle.duration_s) circle["farthest_at_s"].fail("must be < duration_s");
  m.circle.near_singular_radius_m = scenario["near_singular_radius_m"].as_in(kMinRadiusM, kMaxRadiusM);

  const config::Node gains = root["controller"];
  gains.expect_only({"K_v", "K_p", "b_b"});
  m.gains.K_v = gains["K_v"].as_in(0.0, 1e4);
  m.gains.K_p = gains["K_p"].as_in(0.0, 1e6);
  m.gains.b_b = gains["b_b"].as_in(0.0, 1e6);

  const config::Node velocity = root["controller_velocity"];
  velocity.expect_only({"K_p", "b_b"});
  m.velocity_gains.K_p = velocity["K_p"].as_in(0.0, 1e4);
  m.velocity_gains.b_b = velocity["b_b"].as_in(0.0, 1e6);

  const config::Node servo = root["velocity_servo"];
  servo.expect_only({"kp_n_m_s_rad", "ki_n_m_rad"});
  m.velocity_servo.kp_n_m_s_rad = vec3(servo["kp_n_m_s_rad"], 1e-3, 1e4);
  m.velocity_servo.ki_n_m_rad = vec3(servo["ki_n_m_rad"], 0.0, 1e6);

  const config::Node scvs = root["controller_scvs"];
  scvs.expect_only({"G_b_kg_s", "det_switch_kg_m3", "b_m_near_1_kg_m3", "b_b_near_1_kg_m3"});
  m.scvs.G_b_kg_s = scvs["G_b_kg_s"].as_in(0.0, 1e5);
  m.scvs.det_switch_kg_m3 = scvs["det_switch_kg_m3"].as_positive_up_to(1.0);
  m.scvs.b_m_near_1_kg_m3 = scvs["b_m_near_1_kg_m3"].as_positive_up_to(1e6);
  m.scvs.b_b_near_1_kg_m3 = scvs["b_b_near_1_kg_m3"].as_positive_up_to(1e6);

  const config::Node sr = root["controller_pivs_sr"];
  sr.expect_only({"k_n_1_s", "damp_toward_vibration_rate", "dls_sigma_threshold_m", "dls_lambda_max_m"});
  m.pivs_sr.k_n_1_s = sr["k_n_1_s"].as_in(0.0, 1e4);
  m.pivs_sr.damp_toward_vibration_rate = sr["damp_toward_vibration_rate"].as_bool();
  m.pivs_sr.dls_sigma_threshold_m = sr["dls_sigma_threshold_m"].as_in(0.0, 1.0);
  m.pivs_sr.dls_lambda_max_m = sr["dls_lambda_max_m"].as_in(0.0, 1.0);
  return m;
}

}  // namespace trep::model
