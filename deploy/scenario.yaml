# The reference scenario (shared/docs/model.md) through the whole process graph, once per law.
# Paths are relative to the repository root. Every key is optional except runs.
model: model/trep_r.yaml
qos: deploy/qos.xml
domain_id: 0                 # TREP_DOMAIN or --domain override it
clock: lockstep              # lockstep (deterministic) or realtime
plant: sim                   # sim: trep_plant_sim
output_dir: out/scenario
start_timeout_s: 30          # (0, 600]; all participants must match within this
run_timeout_s: 600           # (0, 86400]; a run taking longer is stopped and reported
trajectory:
  radius_m: 0.07             # [0.001, 0.5] and inside the arm's reach; the model's circle; 0.0715 is the near-singular variant
runs:                        # one after the other; each {law, name (default: law), friction, friction_scale (0, 10]}
  - law: pivs                # paper (21)-(24), b_b from the model
  - law: pinv                # b_b = 0: plain pseudoinverse control
  - law: pivs_velocity       # paper (25)-(26), through the plant's joint rate servo
  - law: scvs                # paper (12)-(16)
  - law: pivs_sr             # PIVS + null-space damping + feed-forward of the identified friction
    friction: identified
friction_identification:
  from_run: pivs             # joint friction fitted to this run's log -> <output_dir>/friction.yaml
logger:
  enabled: true              # each run recorded to <output_dir>/<law>.mcap; metrics.json from the logs
  # config: deploy/logger.yaml   # compression, chunk bounds, extra topics
plots: true                  # Fig. 6 panels (PNG) in output_dir from the logs
plot_runs: [pivs, pinv]      # the paper's comparison (scvs leaves the path: its scale hides the rest)
