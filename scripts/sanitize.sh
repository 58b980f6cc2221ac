#!/usr/bin/env bash
# Sanitized test run: scripts/sanitize.sh asan|tsan [extra ctest flags]
#   asan: AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer, into build-asan/
#   tsan: ThreadSanitizer, into build-tsan/
# Builds only the unit-test executables and the lockstep scenario test with the programs it starts,
# then runs every unit test and ScenarioGraph.ReproducesThePaperBitIdenticallyInTwoGraphsOnOneDomain (the launcher
# with the trajectory, controller, plant and logger processes: they inherit the sanitizer options).
# Every process writes its reports to <build>/sanitizer-logs/; any report fails the run.
# Environment: TREP_SANITIZE_BUILD_DIR (build folder), TREP_JOBS (parallel build and test jobs).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
kind=${1:-}
shift || true
case "$kind" in
  asan) sanitize=address,undefined ;;
  tsan) sanitize=thread ;;
  *) echo "usage: $0 asan|tsan [ctest flags]" >&2; exit 2 ;;
esac
build_dir=${TREP_SANITIZE_BUILD_DIR:-$root/build-$kind}
jobs=${TREP_JOBS:-$(nproc)}
supp=$root/tests/sanitizers
logs=$build_dir/sanitizer-logs

start=$(date +%s)
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DTREP_SANITIZE="$sanitize" >/dev/null
cmake --build "$build_dir" -j"$jobs" --target trep_unit_tests test_scenario
built=$(date +%s)

rm -rf "$logs"
mkdir -p "$logs"
case "$kind" in
  asan)
    # new_delete_type_mismatch=0: Fast DDS 2.9 deletes its StatisticsReaderImpl (64 bytes) through
    # ~RTPSReader with the base's size (56), inside libfastrtps at every reader's deletion; ASan has
    # no per-library suppression for this check, so it is off (sized delete only; see README).
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1:new_delete_type_mismatch=0:log_path=$logs/asan"
    export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan"
    ;;
  tsan)
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp:print_suppressions=0:log_path=$logs/tsan"
    ;;
esac

# The scenario test on a domain of its own (110): a normal ctest on this machine uses 71.
export TREP_SCENARIO_DOMAIN=110
# Segments a process killed earlier left behind (only those nobody uses; the test checks for leftovers).
fastdds shm clean >/dev/null 2>&1 || true

cd "$build_dir"
status=0
ctest --output-on-failure -j"$jobs" -L '^unit$' "$@" || status=1
ctest --output-on-failure -R '^ScenarioGraph\.ReproducesThePaperBitIdenticallyInTwoGraphsOnOneDomain$' "$@" || status=1
end=$(date +%s)

# A report in a process whose exit status nobody checked (or a test that passed anyway) fails too.
reports=$(find "$logs" -type f | sort)
if [ -n "$reports" ]; then
  status=1
  for f in $reports; do
    echo "==== $f"
    cat "$f"
  done
fi
echo "sanitize $kind: build $((built - start)) s, tests $((end - built)) s, $(echo "$reports" | grep -c . || true) report file(s)"
exit $status
