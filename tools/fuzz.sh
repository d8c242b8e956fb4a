#!/usr/bin/env bash
# libFuzzer targets (fuzz/): build, seed, run, replay.
#
#   tools/fuzz.sh build                   configure and build every target (clang, into build/fuzz)
#   tools/fuzz.sh run TARGET [SECONDS]    fuzz one target (default 600 s)
#   tools/fuzz.sh all [SECONDS]           every target in turn (default 600 s each)
#   tools/fuzz.sh smoke [SECONDS] [JUNIT] every target for SECONDS (default 30) after replaying its
#                                         seeds and regressions; one JUnit case per target (CI)
#   tools/fuzz.sh seeds                   rewrite fuzz/corpus/TARGET/ from the targets' seed writers
#   tools/fuzz.sh replay TARGET FILE...   run inputs once (a finding, a regression)
#
# Targets: fuzz_sim_requests, fuzz_mjcf, fuzz_bag, fuzz_checkpoint, fuzz_config, fuzz_task_file.
# The working corpus grows in build/fuzz/corpus/TARGET (seeded from
# fuzz/corpus/TARGET); a crash, leak, timeout or sanitizer report stops
# the run and leaves its input in build/fuzz/findings/TARGET/. A fixed
# finding's input goes into fuzz/regressions/TARGET/, which smoke replays.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="$ROOT/build/fuzz"
TARGETS=(fuzz_sim_requests fuzz_mjcf fuzz_bag fuzz_checkpoint fuzz_config fuzz_task_file)
export PATH="/usr/bin:$PATH"  # Debian's python3 for catkin's CMake
# Third-party libraries are not instrumented: their process-lifetime
# caches are not leaks of ours, and their containers trip ASan's overflow check.
export ASAN_OPTIONS="detect_leaks=1:detect_container_overflow=0:allocator_may_return_null=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$ROOT/tools/sanitize.supp:print_suppressions=0"

# Per target: the longest input worth mutating and its extra options.
options() {
  case "$1" in
    fuzz_sim_requests) echo "-max_len=4096" ;;
    fuzz_mjcf) echo "-max_len=65536 -dict=$ROOT/fuzz/mjcf.dict" ;;
    fuzz_bag) echo "-max_len=65536" ;;
    fuzz_checkpoint) echo "-max_len=262144" ;;
    fuzz_config) echo "-max_len=16384" ;;
    fuzz_task_file) echo "-max_len=16384" ;;
    *) echo "unknown target '$1' (one of: ${TARGETS[*]})" >&2; exit 2 ;;
  esac
}

build() {
  if [ ! -f "$ROOT/build/devel/include/rltsc_msgs/Step.h" ]; then
    echo "fuzz: no message headers yet; building the workspace first" >&2
    "$ROOT/rltsc.sh" build
  fi
  local start=$SECONDS
  CC=clang CXX=clang++ cmake -S "$ROOT/fuzz" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 >"$BUILD.configure.log" 2>&1 \
    || { tail -20 "$BUILD.configure.log"; exit 1; }
  cmake --build "$BUILD" -j"$(nproc)" --target "${TARGETS[@]}" >"$BUILD.build.log" 2>&1 \
    || { grep -m20 -E "error|Error" "$BUILD.build.log"; exit 1; }
  echo "fuzz: targets built in $((SECONDS - start)) s" >&2
}

# Runs libFuzzer on TARGET for SECONDS; exit status: libFuzzer's.
fuzz() {
  local target="$1" seconds="$2" corpus="$BUILD/corpus/$1" findings="$BUILD/findings/$1"
  mkdir -p "$corpus" "$findings"
  cp -n "$ROOT/fuzz/corpus/$target/"* "$corpus/" 2>/dev/null || true
  # shellcheck disable=SC2046
  (cd "$findings" && "$BUILD/$target" $(options "$target") -max_total_time="$seconds" -timeout=20 \
    -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$findings/" "$corpus")
}

# Every seed and regression input once.
replay() {
  local target="$1" input inputs=()
  shift
  # The target runs in $BUILD: inputs named from here are made absolute.
  for input in "$@"; do inputs+=("$(realpath -m -- "$input")"); done
  # shellcheck disable=SC2046
  (cd "$BUILD" && "$BUILD/$target" $(options "$target") -timeout=20 -rss_limit_mb=4096 "${inputs[@]}")
}

inputs_of() {
  find "$ROOT/fuzz/corpus/$1" "$ROOT/fuzz/regressions/$1" -type f 2>/dev/null | sort
}

smoke() {
  local seconds="$1" junit="$2" failures=0 cases=""
  for target in "${TARGETS[@]}"; do
    local log="$BUILD/smoke_$target.log" start=$SECONDS message=""
    mapfile -t inputs < <(inputs_of "$target")
    if ! replay "$target" "${inputs[@]}" >"$log" 2>&1; then
      message="a seed or regression input fails (log: $log)"
    elif ! fuzz "$target" "$seconds" >>"$log" 2>&1; then
      message="libFuzzer found a problem within $seconds s: $(grep -m1 -E 'ERROR|SUMMARY|deadly|timeout' "$log" | tr -d '"<>&') (input in $BUILD/findings/$target/, log: $log)"
    fi
    local runs
    runs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)"
    echo "fuzz: $target: ${runs:-0} inputs in $((SECONDS - start)) s${message:+, FAILED: $message}" >&2
    cases+="  <testcase classname=\"fuzz\" name=\"$target\" time=\"$((SECONDS - start))\">"
    if [ -n "$message" ]; then
      failures=$((failures + 1))
      cases+="<failure message=\"$message\"/>"
    fi
    cases+="</testcase>"$'\n'
  done
  if [ -n "$junit" ]; then
    mkdir -p "$(dirname "$junit")"
    printf '%s\n<testsuite name="fuzz" tests="%d" failures="%d">\n%s</testsuite>\n' \
      '<?xml version="1.0" encoding="UTF-8"?>' "${#TARGETS[@]}" "$failures" "$cases" >"$junit"
  fi
  return "$((failures > 0))"
}

cmd="${1:-}"
shift || true
mkdir -p "$BUILD"
case "$cmd" in
  build) build ;;
  run) build; fuzz "$1" "${2:-600}" ;;
  all)
    build
    status=0
    for target in "${TARGETS[@]}"; do fuzz "$target" "${1:-600}" || status=$?; done
    exit "$status" ;;
  smoke) build; smoke "${1:-30}" "${2:-}" ;;
  seeds)
    build
    for target in "${TARGETS[@]}"; do
      rm -rf "$ROOT/fuzz/corpus/$target"
      (cd "$BUILD" && RLTSC_FUZZ_WRITE_SEEDS="$ROOT/fuzz/corpus/$target" "$BUILD/$target")
      echo "fuzz: $target: $(find "$ROOT/fuzz/corpus/$target" -type f | wc -l) seeds"
    done ;;
  replay) build; replay "$@" ;;
  *) sed -n '2,17p' "$0"; exit 2 ;;
esac
