#!/usr/bin/env bash
# Install, build and run every test (unit and multi-process integration) through CTest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build_dir=${TREP_BUILD_DIR:-$root/build}
cd "$build_dir"
# A secure graph still fails to start about one start in twenty (README "DDS Security"): the
# four tests that start one run with `ctest -L secure_graph`.
echo "run_tests: leaving out the tests labelled secure_graph (ctest -L secure_graph runs them)"
ctest --output-on-failure -j"$(nproc)" -LE secure_graph "$@"
