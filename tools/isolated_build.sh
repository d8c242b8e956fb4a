#!/usr/bin/env bash
# The workspace built the isolated ways ROS users build, each package in a
# CMake project of its own that finds the others through find_package and
# their catkin exports, then every package's tests run there:
#
#   tools/isolated_build.sh cmi [DIR] [--no-tests]           catkin_make_isolated
#   tools/isolated_build.sh catkin-build [DIR] [--no-tests]  catkin build (catkin-tools)
#   tools/isolated_build.sh WAY [DIR] --tests-only           the tests of an earlier build in DIR
#
# DIR (default /tmp/rltsc_isolated_<way>) gets a copy of the sources (what
# git tracks plus untracked files it does not ignore) under src/, and the
# build, devel and log folders. The last line is "N passed, N failed" over
# the packages' JUnit results, as in ./rltsc.sh test; exit status 0 when the
# build succeeded and nothing failed. catkin-tools is among the packages
# ./rltsc.sh installs (its commands build with catkin_make, the fastest
# way here).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PACKAGES=(rltsc_msgs rltsc_sim rltsc_agent rltsc_tools)  # in dependency order

way="${1:-}"
case "$way" in
  cmi | catkin-build) shift ;;
  *) sed -n '2,16p' "$0"; exit 2 ;;
esac
dir="/tmp/rltsc_isolated_$way"
tests=1 build=1
for arg in "$@"; do
  case "$arg" in
    --no-tests) tests=0 ;;
    --tests-only) build=0 ;;
    -*) echo "unknown option $arg" >&2; exit 2 ;;
    *) dir="$arg" ;;
  esac
done

log() { printf '[isolated] %s\n' "$*" >&2; }
# Debian's catkin tools run on /usr/bin/python3, not whatever python3 is first on PATH.
export PATH="/usr/bin:$PATH"
export ROS_HOME="$dir/ros_home"
cmake_args=(-DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release)

copy_sources() {
  rm -rf "$dir/src"
  mkdir -p "$dir/src"
  if git -C "$ROOT" rev-parse --git-dir >/dev/null 2>&1; then
    (cd "$ROOT" && git ls-files -z --cached --others --exclude-standard) \
      | (cd "$ROOT" && tar --null -T - -cf -) | tar -C "$dir/src" -xf -
  else
    (cd "$ROOT" && tar --exclude=./build --exclude=./runs -cf - .) | tar -C "$dir/src" -xf -
  fi
}

build_cmi() {
  rm -rf "$dir/build" "$dir/devel"
  (cd "$dir" && catkin_make_isolated --source src --build build --devel devel "${cmake_args[@]}" \
    -j"$(nproc)") >"$dir/build.log" 2>&1
}

build_catkin_tools() {
  command -v catkin >/dev/null \
    || { log "catkin (catkin-tools) is not installed: ./rltsc.sh build installs it"; exit 1; }
  rm -rf "$dir/build" "$dir/devel" "$dir/logs" "$dir/.catkin_tools"
  {
    catkin init --workspace "$dir"
    catkin config --workspace "$dir" --source-space src --cmake-args "${cmake_args[@]}"
    catkin build --workspace "$dir" --no-status --no-notify -j"$(nproc)"
  } >"$dir/build.log" 2>&1
}

# Every package's run_tests in its own build folder, in the environment of
# the whole workspace: catkin build links the packages' devel spaces into
# one; catkin_make_isolated chains one per package, the last holds all.
run_tests() {
  local setup="$dir/devel/setup.bash"
  if [ "$way" = cmi ]; then setup="$dir/devel/${PACKAGES[-1]}/setup.bash"; fi
  set +u
  # shellcheck disable=SC1090
  source "$setup"
  set -u
  local results="$dir/test_results"
  rm -rf "$results"
  mkdir -p "$results"
  for package in "${PACKAGES[@]}"; do
    log "tests of $package"
    rm -rf "$dir/build/$package/test_results"
    {
      make -C "$dir/build/$package" -j"$(nproc)" tests
      make -C "$dir/build/$package" -j1 run_tests
    } >"$dir/test_$package.log" 2>&1 || true
    if [ -d "$dir/build/$package/test_results" ]; then
      cp -r "$dir/build/$package/test_results/." "$results/"
    fi
  done
  /usr/bin/python3 "$ROOT/.ci/count_results.py" "$results"
}

mkdir -p "$dir"
if [ "$build" -eq 1 ]; then
  log "sources into $dir/src"
  copy_sources
  log "building with $way (log: $dir/build.log)"
  start=$SECONDS
  if [ "$way" = cmi ]; then build_cmi || { tail -n 40 "$dir/build.log"; log "build failed"; exit 1; }
  else build_catkin_tools || { tail -n 40 "$dir/build.log"; log "build failed"; exit 1; }
  fi
  log "built in $((SECONDS - start)) s"
fi
[ "$tests" -eq 1 ] || exit 0
start=$SECONDS
run_tests
log "tests took $((SECONDS - start)) s"
