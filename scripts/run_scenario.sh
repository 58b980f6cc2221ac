#!/usr/bin/env bash
# The main job: install, build, run the reference scenario through the whole process graph with
# every control law (out/scenario/), then the near-singular variant (out/near_singular/), then the
# velocity laws through the hardware bridge and the emulated robot (out/hw_emulator/).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build_dir=${TREP_BUILD_DIR:-$root/build}
"$build_dir/deploy/trep_launch" --config "$root/deploy/scenario.yaml" --bin-dir "$build_dir" "$@"
"$build_dir/deploy/trep_launch" --config "$root/deploy/near_singular.yaml" --bin-dir "$build_dir" "$@"
"$build_dir/deploy/trep_launch" --config "$root/deploy/hw_emulator.yaml" --bin-dir "$build_dir" "$@"
