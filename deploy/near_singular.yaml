# model.md's near-singular variant (radius 0.0715 m, ~3 mm reach margin): plain PIVS gets violent,
# pivs_sr is the issue's answer. Same layout as deploy/scenario.yaml.
model: model/trep_r.yaml
qos: deploy/qos.xml
domain_id: 0
clock: lockstep
plant: sim
output_dir: out/near_singular
trajectory:
  radius_m: 0.0715
logger:
  enabled: true
plots: true
runs:
  - law: pivs
  - law: pivs_sr
    friction: identified
friction_identification:
  from_run: pivs
