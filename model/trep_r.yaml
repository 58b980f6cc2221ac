# TREP-R model of this project: the numbers of shared/docs/model.md, in SI units (angles in deg
# where the key says so). Plant, controller, trajectory and tests all read this file.
links:
  # Each link: a uniform bar (CoM at L/2, I = m L^2/12) plus a point mass at its distal end
  # (joint-2 motor, joint-3 motor, end effector); the rigid-body values are folded from these.
  - {length_m: 0.200, bar_mass_kg: 0.60, end_mass_kg: 0.50}
  - {length_m: 0.093, bar_mass_kg: 0.30, end_mass_kg: 0.50}
  - {length_m: 0.200, bar_mass_kg: 0.60, end_mass_kg: 0.40}
base:
  cart_mass_kg: 4.0           # base body incl. joint-1 motor; H_b = cart + arm = 6.9 kg
  stiffness_n_m: 2450.0
  damping_n_s_m: 5.2
joint_friction_n_m_s_rad: [0.05, 0.05, 0.05]   # plant only; tau_f = -D_m dq
limits:
  tau_nm: [5.0, 3.0, 3.0]
  dq_rad_s: [6.0, 6.0, 6.0]
  q_min_deg: [0.0, -150.0, -150.0]
  q_max_deg: [180.0, 150.0, 150.0]
initial_state:
  q_deg: [139.6, -111.2, 103.0]
  dq_rad_s: [0.0, 0.0, 0.0]
  base_x_m: 0.0
  base_dx_m_s: 0.0
scenario:
  control_period_s: 0.001
  circle:
    radius_m: 0.07
    duration_s: 3.0
    hold_s: 1.0
    farthest_at_s: 1.25        # centre direction rule: farthest point from joint 1 at this time
  near_singular_radius_m: 0.0715
controller:
  K_v: 200.0                   # [1/s]
  K_p: 2500.0                  # [1/s^2]
  b_b: 20000.0                 # [1/(m^3 s)], project sign convention n_bd = J_y x J_x
