#!/usr/bin/env bash
# The main job: install, build, run the reference scenario through the whole process graph.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build_dir=${TREP_BUILD_DIR:-$root/build}
exec "$build_dir/deploy/trep_launch" --config "$root/deploy/scenario.yaml" --bin-dir "$build_dir" "$@"
