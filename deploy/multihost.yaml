# The reference scenario with the graph split across two computers (README "Two computers"):
# the plant (or the bridge, plant: hw) on the robot's computer, the rest on the control computer,
# which also runs the Discovery Server. Start one launcher on each, the same config on both:
#   robot$   deploy/launch --config deploy/multihost.yaml --host robot
#   control$ deploy/launch --config deploy/multihost.yaml --host control
model: model/trep_r.yaml
qos: deploy/qos_multihost.xml  # UDP only, discovery through the server
graph: lab                     # both launchers name the same graph (each run: lab-<run>)
domain_id: 0
clock: lockstep
plant: sim
output_dir: out/multihost
hosts:
  control: [logger, trajectory, controller]
  robot: [plant]
discovery_server:
  host: control                # its launcher starts fast-discovery-server
  address: 10.0.0.1            # the control computer's address on the robot's network
  port: 11811
trajectory:
  radius_m: 0.07
runs:
  - law: pivs
  - law: pinv
  - law: pivs_velocity
  - law: scvs
logger:
  enabled: true
plots: true
plot_runs: [pivs, pinv]
