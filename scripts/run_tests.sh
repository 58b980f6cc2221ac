#!/usr/bin/env bash
# Install, build and run every test (unit and multi-process integration) through CTest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build_dir=${TREP_BUILD_DIR:-$root/build}
cd "$build_dir"
ctest --output-on-failure -j"$(nproc)" "$@"
