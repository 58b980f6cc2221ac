# What only the emulated TREP-R knows (trep_robot_emulator --config); scales come from device.yaml.
seed: 1                         # noise and packet loss, separate streams
robot_clock_start_s: 1000.0     # the robot's clock at the first sensor packet (the stack must not assume 0)
paced_timeout_s: 0.1            # --paced: a period whose answer is not here within this counts as missed
gauge:
  noise_counts: 2.0             # white noise sigma [counts]
  offset_counts: 1234           # true constant offset [counts] (0.38 mm): what the bridge's tare removes
accelerometer:
  noise_m_s2: 0.01              # white noise sigma (when device.yaml has one)
transport:                      # each direction, each packet
  delay_us: 0                   # one-way delay
  loss_probability: 0.0         # e.g. 0.01 for 1 %
log_flush_lines: 500            # --log is written out every this many periods (and at exit)
