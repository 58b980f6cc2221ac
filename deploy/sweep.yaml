# A sweep: every combination of the lists below is one variant, run in a graph of its own, up to
# --jobs at a time (default: the cores available). Same keys as deploy/scenario.yaml, with `sweep`
# in place of `runs`.
model: model/trep_r.yaml
qos: deploy/qos.xml
domain_id: 0                 # job j of --jobs runs its variants on domain domain_id + j
output_dir: out/sweep
sweep:
  law: [pivs, pinv, pivs_velocity, pivs_sr]   # any of the launcher's laws, each once
  radius_m: [0.065, 0.07, 0.0715]             # [0.001, 0.5] and inside the arm's reach; 0.0715 is the near-singular variant
  # friction: out/scenario/friction.yaml      # the friction model pivs_sr feeds forward (e.g. the one run_scenario.sh identified)
  # friction_scale: [0.5, 1.0, 1.2]           # (0, 10]: scales it; varies only the laws that use it (pivs_sr)
logger:
  enabled: true              # each variant recorded to <output_dir>/v<k>/<law>.mcap; the metrics from the logs
