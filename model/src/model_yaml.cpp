#include <cmath>

#include "trep/components/config.hpp"
#include "trep/model/model.hpp"

namespace trep::model {
namespace {

Vec3 vec3(const config::Node& n) {
  const auto a = n.as_array<3>();
  return {a[0], a[1], a[2]};
}

Vec3 deg_to_rad(const Vec3& deg) { return deg * (M_PI / 180.0); }

}  // namespace

TrepModel load_model(const std::string& path) {
  const config::Node root = config::Node::load_file(path);
  root.expect_only({"links", "base", "joint_friction_n_m_s_rad", "limits", "initial_state", "scenario",
                    "controller", "controller_velocity", "velocity_servo", "controller_scvs", "controller_pivs_sr"});
  TrepModel m;
  const config::Node links = root["links"];
  if (links.size() != 3) links.fail("expected 3 links");
  for (std::size_t i = 0; i < 3; ++i) {
    const config::Node l = links.at(i);
    l.expect_only({"length_m", "bar_mass_kg", "end_mass_kg"});
    m.params.links[i] = fold_link(l["length_m"].as_positive(), l["bar_mass_kg"].as_positive(),
                                  l["end_mass_kg"].as_nonnegative());
  }
  const config::Node base = root["base"];
  base.expect_only({"cart_mass_kg", "stiffness_n_m", "damping_n_s_m"});
  m.params.cart_mass_kg = base["cart_mass_kg"].as_positive();
  m.params.base_stiffness_n_m = base["stiffness_n_m"].as_positive();
  m.params.base_damping_n_s_m = base["damping_n_s_m"].as_nonnegative();
  const config::Node friction = root["joint_friction_n_m_s_rad"];
  m.params.joint_friction_n_m_s = vec3(friction);
  if ((m.params.joint_friction_n_m_s.array() < 0).any()) friction.fail("must be >= 0");

  const config::Node limits = root["limits"];
  limits.expect_only({"tau_nm", "dq_rad_s", "q_min_deg", "q_max_deg"});
  m.params.limits.tau_nm = vec3(limits["tau_nm"]);
  m.params.limits.dq_rad_s = vec3(limits["dq_rad_s"]);
  if ((m.params.limits.tau_nm.array() <= 0).any()) limits["tau_nm"].fail("must be > 0");
  if ((m.params.limits.dq_rad_s.array() <= 0).any()) limits["dq_rad_s"].fail("must be > 0");
  m.params.limits.q_min_rad = deg_to_rad(vec3(limits["q_min_deg"]));
  m.params.limits.q_max_rad = deg_to_rad(vec3(limits["q_max_deg"]));
  if ((m.params.limits.q_min_rad.array() >= m.params.limits.q_max_rad.array()).any())
    limits["q_max_deg"].fail("must exceed q_min_deg");

  const config::Node init = root["initial_state"];
  init.expect_only({"q_deg", "dq_rad_s", "base_x_m", "base_dx_m_s"});
  m.initial_state.q = deg_to_rad(vec3(init["q_deg"]));
  m.initial_state.dq = vec3(init["dq_rad_s"]);
  m.initial_state.base_x_m = init["base_x_m"].as_double();
  m.initial_state.base_dx_m_s = init["base_dx_m_s"].as_double();

  const config::Node scenario = root["scenario"];
  scenario.expect_only({"control_period_s", "circle", "near_singular_radius_m"});
  m.control_period_s = scenario["control_period_s"].as_positive();
  const config::Node circle = scenario["circle"];
  circle.expect_only({"radius_m", "duration_s", "hold_s", "farthest_at_s"});
  m.circle.radius_m = circle["radius_m"].as_positive();
  m.circle.duration_s = circle["duration_s"].as_positive();
  m.circle.hold_s = circle["hold_s"].as_nonnegative();
  m.circle.farthest_at_s = circle["farthest_at_s"].as_positive();
  if (m.circle.farthest_at_s >= m.circle.duration_s) circle["farthest_at_s"].fail("must be < duration_s");
  m.circle.near_singular_radius_m = scenario["near_singular_radius_m"].as_positive();

  const config::Node gains = root["controller"];
  gains.expect_only({"K_v", "K_p", "b_b"});
  m.gains.K_v = gains["K_v"].as_nonnegative();
  m.gains.K_p = gains["K_p"].as_nonnegative();
  m.gains.b_b = gains["b_b"].as_double();

  const config::Node velocity = root["controller_velocity"];
  velocity.expect_only({"K_p", "b_b"});
  m.velocity_gains.K_p = velocity["K_p"].as_nonnegative();
  m.velocity_gains.b_b = velocity["b_b"].as_double();

  const config::Node servo = root["velocity_servo"];
  servo.expect_only({"kp_n_m_s_rad", "ki_n_m_rad"});
  m.velocity_servo.kp_n_m_s_rad = vec3(servo["kp_n_m_s_rad"]);
  m.velocity_servo.ki_n_m_rad = vec3(servo["ki_n_m_rad"]);
  if ((m.velocity_servo.kp_n_m_s_rad.array() <= 0).any()) servo["kp_n_m_s_rad"].fail("must be > 0");
  if ((m.velocity_servo.ki_n_m_rad.array() < 0).any()) servo["ki_n_m_rad"].fail("must be >= 0");

  const config::Node scvs = root["controller_scvs"];
  scvs.expect_only({"G_b_kg_s", "det_switch_kg_m3", "b_m_near_1_kg_m3", "b_b_near_1_kg_m3"});
  m.scvs.G_b_kg_s = scvs["G_b_kg_s"].as_nonnegative();
  m.scvs.det_switch_kg_m3 = scvs["det_switch_kg_m3"].as_positive();
  m.scvs.b_m_near_1_kg_m3 = scvs["b_m_near_1_kg_m3"].as_positive();
  m.scvs.b_b_near_1_kg_m3 = scvs["b_b_near_1_kg_m3"].as_positive();

  const config::Node sr = root["controller_pivs_sr"];
  sr.expect_only({"k_n_1_s", "damp_toward_vibration_rate", "dls_sigma_threshold_m", "dls_lambda_max_m"});
  m.pivs_sr.k_n_1_s = sr["k_n_1_s"].as_nonnegative();
  m.pivs_sr.damp_toward_vibration_rate = sr["damp_toward_vibration_rate"].as_bool();
  m.pivs_sr.dls_sigma_threshold_m = sr["dls_sigma_threshold_m"].as_nonnegative();
  m.pivs_sr.dls_lambda_max_m = sr["dls_lambda_max_m"].as_nonnegative();
  return m;
}

}  // namespace trep::model
