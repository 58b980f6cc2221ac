# TREP-R model of this project: the numbers of shared/docs/model.md, in SI units (angles in deg
# where the key says so). Plant, controller, trajectory and tests all read this file.
# [a, b] after a key is its allowed range (checked at load; a value outside names the key).
links:
  # Each link: a uniform bar (CoM at L/2, I = m L^2/12) plus a point mass at its distal end
  # (joint-2 motor, joint-3 motor, end effector); the rigid-body values are folded from these.
  # length_m [0.01, 2], bar_mass_kg [0.01, 50], end_mass_kg [0, 50]
  - {length_m: 0.200, bar_mass_kg: 0.60, end_mass_kg: 0.50}
  - {length_m: 0.093, bar_mass_kg: 0.30, end_mass_kg: 0.50}
  - {length_m: 0.200, bar_mass_kg: 0.60, end_mass_kg: 0.40}
base:
  cart_mass_kg: 4.0           # [0.1, 500]; base body incl. joint-1 motor; H_b = cart + arm = 6.9 kg
  stiffness_n_m: 2450.0       # [1, 1e7]
  damping_n_s_m: 5.2          # [0, 1e5]
joint_friction_n_m_s_rad: [0.05, 0.05, 0.05]   # [0, 10] each; plant only; tau_f = -D_m dq
limits:
  tau_nm: [5.0, 3.0, 3.0]     # [0.001, 1000] each
  dq_rad_s: [6.0, 6.0, 6.0]   # [0.001, 100] each
  q_min_deg: [0.0, -150.0, -150.0]   # [-360, 360] each, below q_max_deg
  q_max_deg: [180.0, 150.0, 150.0]   # [-360, 360] each
initial_state:
  q_deg: [139.6, -111.2, 103.0]   # within limits.q_min_deg..q_max_deg
  dq_rad_s: [0.0, 0.0, 0.0]   # within +-limits.dq_rad_s
  base_x_m: 0.0               # [-0.05, 0.05]
  base_dx_m_s: 0.0            # [-1, 1]
scenario:
  control_period_s: 0.001     # [1e-4, 0.1]
  circle:
    radius_m: 0.07             # [0.001, 0.5], and the circle inside the arm's reach
    duration_s: 3.0            # [0.1, 600]
    hold_s: 1.0                # [0, 600]
    farthest_at_s: 1.25        # (0, duration_s); centre direction rule: farthest point from joint 1 at this time
  near_singular_radius_m: 0.0715   # [0.001, 0.5]
controller:
  K_v: 200.0                   # [1/s], [0, 1e4]
  K_p: 2500.0                  # [1/s^2], [0, 1e6]
  b_b: 20000.0                 # [1/(m^3 s)], [0, 1e6], project sign convention n_bd = J_y x J_x
controller_velocity:           # resolved velocity PIVS, paper (25)-(26); model.md's velocity section
  K_p: 50.0                    # [1/s], [0, 1e4]
  b_b: 20000.0                 # [1/(m^3 s)], [0, 1e6], same sign convention as controller.b_b
velocity_servo:                # plant-side continuous-time joint rate PI for velocity-mode commands, torque-limited
  # Slowest coupled mode of H_m^-1 diag(kp) >= 30 Hz at q0 and the final posture (10x the base mode),
  # per-joint step time constant ~1 ms; the fastest mode (~1e4 1/s) bounds the plant's integrator step.
  kp_n_m_s_rad: [84.0, 17.0, 11.0]   # [0.001, 1e4] each
  ki_n_m_rad: [840.0, 170.0, 110.0]   # [0, 1e6] each; integral corner 10 1/s, well below the bandwidth
controller_scvs:               # SCVS, paper (12)-(16), rows ordered J_vs' = [J_y; J_x; H_bm]
  G_b_kg_s: 100.0              # [0, 1e5]; active damper H_bm q'' = G_b x_b'
  det_switch_kg_m3: 1.0e-3     # (0, 1]; below this |det J_vs| b_m, b_b switch to the constants
  b_m_near_1_kg_m3: 1000.0     # (0, 1e6]; = 1 / det_switch: continuous at the switch
  b_b_near_1_kg_m3: 1000.0     # (0, 1e6]
controller_pivs_sr:            # singularity-robust PIVS (issue 4)
  k_n_1_s: 20.0                # [0, 1e4]; null-space damping -k_n ((I - J+ J) q' - b_b n_bd x_b); 5 diverged at 1.5x friction
  damp_toward_vibration_rate: true  # damp the self-motion toward paper (26)'s b_b n_bd x_b, not toward 0
  dls_sigma_threshold_m: 0.05  # [0, 1]; feedback-only DLS (no friction model): damping 0 above this sigma_min(J)
  dls_lambda_max_m: 0.04       # [0, 1]; DLS damping at sigma_min(J) = 0
