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
controller_velocity:           # resolved velocity PIVS, paper (25)-(26); model.md's velocity section
  K_p: 50.0                    # [1/s]
  b_b: 20000.0                 # [1/(m^3 s)], same sign convention as controller.b_b
velocity_servo:                # plant-side continuous-time joint rate PI for velocity-mode commands, torque-limited
  # Slowest coupled mode of H_m^-1 diag(kp) >= 30 Hz at q0 and the final posture (10x the base mode),
  # per-joint step time constant ~1 ms; the fastest mode (~1e4 1/s) bounds the plant's integrator step.
  kp_n_m_s_rad: [84.0, 17.0, 11.0]
  ki_n_m_rad: [840.0, 170.0, 110.0]   # integral corner 10 1/s, well below the bandwidth
controller_scvs:               # SCVS, paper (12)-(16), rows ordered J_vs' = [J_y; J_x; H_bm]
  G_b_kg_s: 100.0              # active damper H_bm q'' = G_b x_b'
  det_switch_kg_m3: 1.0e-3     # below this |det J_vs| b_m, b_b switch to the constants
  b_m_near_1_kg_m3: 1000.0     # = 1 / det_switch: continuous at the switch
  b_b_near_1_kg_m3: 1000.0
controller_pivs_sr:            # singularity-robust PIVS (issue 4)
  k_n_1_s: 20.0                # null-space damping -k_n ((I - J+ J) q' - b_b n_bd x_b); 5 diverged at 1.5x friction
  damp_toward_vibration_rate: true  # damp the self-motion toward paper (26)'s b_b n_bd x_b, not toward 0
  dls_sigma_threshold_m: 0.05  # feedback-only DLS (no friction model): damping 0 above this sigma_min(J)
  dls_lambda_max_m: 0.04       # DLS damping at sigma_min(J) = 0
