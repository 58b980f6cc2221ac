# TREP-R's I/O computer as the bridge sees it (PROTOCOL.md); the emulator reads the same file, so
# these are also the emulated robot's resolutions. Every key is required unless marked optional.
transport:
  robot: 127.0.0.1:30500        # the robot's UDP endpoint: sensor packets come from here, commands go here
  bridge: 127.0.0.1:30501       # the bridge binds this (port 0: ephemeral); the robot sends its packets here
  # allow_remote: false         # optional; addresses off 127.0.0.0/8 are refused unless true
  receive_timeout_s: 0.1        # the bridge gives up on a robot silent for this long
  watchdog_periods: 10          # the robot stops after this many periods without a valid command
  max_answer_age_periods: 3     # a command must answer one of the robot's last 3 sensor packets (<= 16)
encoders:                       # q [rad] = (counts - zero_offset_counts) / counts_per_rad, joint side
  counts_per_rev: [131072, 131072, 131072]   # 2^17 per revolution (or counts_per_rad: [...], not both)
  zero_offset_counts: [1024, -2048, 512]     # counts at q = 0 (absolute encoders)
gauge:                          # base_x [m] = (counts - offset_counts) / counts_per_m; + is the base's +X
  counts_per_m: 3276800         # 16 bit over +-10 mm: 65536 counts / 0.02 m (0.305 um per count)
  offset_counts: 0              # the bridge tares this at start (tare.samples readings at rest)
  adc_min_counts: -32768        # the ADC's ends: a reading there is saturated
  adc_max_counts: 32767
accelerometer:                  # base_ddx [m/s^2] = (counts - offset_counts) / counts_per_m_s2
  present: true                 # the sensor packet then carries accel_counts (flag bit 1)
  counts_per_m_s2: 1000         # 1 mm/s^2 per count
  offset_counts: 0
limits:                         # what the bridge sends and the robot applies stays inside these
  base_x_max_m: 0.008           # base deflection that stops the bridge (inside the gauge's +-10 mm)
  # q_min_deg, q_max_deg, dq_rad_s: optional, default the model's limits (model/trep_r.yaml)
tare:
  samples: 500                  # gauge readings averaged for the offset (0.5 s at 1 kHz)
homing:                         # the move to the plan's start posture before motion
  max_rate_rad_s: 0.2           # fastest joint while homing
  max_accel_rad_s2: 1.0         # rate change per second while homing (gentle on the base)
  gain_1_s: 2.0                 # rate = gain * remaining angle, until max_rate
  tolerance_deg: 0.05           # homed when every joint is this close
estimator:                      # optional (these are the defaults): how the bridge estimates rates and accelerations
  rate:                         # dq, base_dx: a cubic through the last 25 samples, its slope 3 periods back
    window_periods: 25
    degree: 3
    lag_periods: 3              # the delay of the estimate
  acceleration:                 # ddq (and base_ddx without the accelerometer): a quartic over 51, 15 back
    window_periods: 51
    degree: 4
    lag_periods: 15
  use_accelerometer: true       # base_ddx is the accelerometer's reading when the packet carries one
