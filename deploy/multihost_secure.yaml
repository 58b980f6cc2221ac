# The reference scenario split across two computers with DDS Security (README "Two computers"):
# no discovery server (Fast DDS 2.9.1's does not take part in the secure handshake); every
# participant announces itself by unicast to both computers. Make the material once
# (deploy/security/make_security.sh out/security) and copy out/security to the other computer.
#   robot$   deploy/launch --config deploy/multihost_secure.yaml --host robot
#   control$ deploy/launch --config deploy/multihost_secure.yaml --host control
model: model/trep_r.yaml
qos: deploy/qos_multihost.xml  # UDP only
graph: lab
domain_id: 0
clock: lockstep
plant: sim
output_dir: out/multihost
security:
  enabled: true
  dir: out/security
hosts:
  control: [logger, trajectory, controller]
  robot: [plant]
discovery_peers:               # every computer's address on the robot's network
  control: 10.0.0.1
  robot: 10.0.0.2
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
