#!/usr/bin/env bash
# Configures and builds the project into build/ (Release, ccache when present).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${TREP_BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build_dir" -j"$(nproc)"
