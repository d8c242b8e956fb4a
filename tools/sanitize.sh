#!/usr/bin/env bash
# The simulator and learner core unit tests built with AddressSanitizer +
# UndefinedBehaviorSanitizer (plain CMake, no ROS) and run.
#
#   tools/sanitize.sh [sim|agent|all] [GTEST_FILTER]      (default: all, every test)
#
# Builds in build/sanitize/<part>; a sanitizer report stops the test with a
# non-zero exit (halt_on_error). Leaks inside third-party libraries that
# keep process-lifetime caches (libtorch/oneDNN, OpenBLAS, Mesa, MuJoCo's
# plugin registry) are suppressed by tools/sanitize.supp; our own are not.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
part="${1:-all}"
filter="${2:-*}"
FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g -O1"
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:detect_container_overflow=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$ROOT/tools/sanitize.supp:print_suppressions=0"

run_part() {  # name, source folder, test option
  local name="$1" source="$2" option="$3" build="$ROOT/build/sanitize/$1"
  echo "sanitize: building $name in $build"
  cmake -S "$ROOT/$source" -B "$build" -DCMAKE_BUILD_TYPE=Debug -D"$option"=ON \
    -DCMAKE_C_FLAGS="$FLAGS" -DCMAKE_CXX_FLAGS="$FLAGS" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >"$build.configure.log" 2>&1 \
    || { tail -20 "$build.configure.log"; exit 1; }
  cmake --build "$build" -j"$(nproc)" --target "rltsc_${name}_core_test" >"$build.build.log" 2>&1 \
    || { grep -m20 -E "error|Error" "$build.build.log"; exit 1; }
  echo "sanitize: running rltsc_${name}_core_test --gtest_filter='$filter'"
  local start=$SECONDS
  "$build/rltsc_${name}_core_test" --gtest_filter="$filter" 2>&1 | tee "$build.test.log" | grep -E '^\[  (PASSED|FAILED) |ERROR: |runtime error|SUMMARY' || true
  local status=${PIPESTATUS[0]}
  echo "sanitize: rltsc_${name}_core_test exit $status after $((SECONDS - start)) s (log: $build.test.log)"
  return "$status"
}

mkdir -p "$ROOT/build/sanitize"
status=0
case "$part" in
  sim) run_part sim rltsc_sim/core RLTSC_SIM_CORE_TESTS || status=$? ;;
  agent) run_part agent rltsc_agent/core RLTSC_AGENT_CORE_TESTS || status=$? ;;
  all)
    run_part sim rltsc_sim/core RLTSC_SIM_CORE_TESTS || status=$?
    run_part agent rltsc_agent/core RLTSC_AGENT_CORE_TESTS || status=$? ;;
  *) echo "usage: tools/sanitize.sh [sim|agent|all] [GTEST_FILTER]" >&2; exit 2 ;;
esac
exit "$status"
