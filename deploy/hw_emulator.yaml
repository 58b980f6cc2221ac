# The hardware path against the emulated robot: trep_hw_bridge (plant: hw) speaking the device
# protocol (hw_bridge/PROTOCOL.md) to trep_robot_emulator, velocity laws only (the robot is
# velocity-servoed). Lockstep runs pace the emulator by the bridge's answers (deterministic);
# real-time runs let the emulator's 1 kHz clock pace the graph. Same layout as deploy/scenario.yaml.
model: model/trep_r.yaml
qos: deploy/qos.xml
domain_id: 0
clock: lockstep
plant: hw
hw:
  device: hw_bridge/device.yaml          # scales, limits, tare, homing (the emulator reads it too)
  emulator: true                         # start trep_robot_emulator; false: the robot at the device file's address
  emulator_config: hw_bridge/emulator.yaml
  paced_timeout_s: 5                     # (0, 60]; lockstep: the paced emulator waits this long for each answer
output_dir: out/hw_emulator
trajectory:
  radius_m: 0.07
logger:
  enabled: true
plots: true
plot_runs: [pivs_velocity, pinv_velocity]
runs:
  - law: pivs_velocity                   # paper (25)-(26) through the bridge and the robot's rate servo
  - law: pinv_velocity                   # b_b = 0: the base rings up through the rate servo (model.md) until
    allow_safe_stop: true                #   the bridge's 8 mm base limit stops the arm: a result, not a failure
  - law: pivs_velocity
    name: pivs_velocity_realtime
    clock: realtime
  - law: pinv_velocity
    name: pinv_velocity_realtime
    clock: realtime
    allow_safe_stop: true
