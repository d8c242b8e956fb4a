#!/usr/bin/env bash
# RLTSC entry point. Installs what is missing, builds, then runs a job.
#
#   ./rltsc.sh train [roslaunch args]  short training session through ROS (train.launch: rltsc,
#                                      cartpole swingup, from pixels; ends by itself, log and
#                                      checkpoint in runs/quickstart), e.g. env_steps:=100000
#   ./rltsc.sh train-local [k=v ...]   the same in one process (rltsc_train), e.g. env_steps=100000
#   ./rltsc.sh eval checkpoint:=DIR    a checkpoint evaluated for 10 episodes (eval.launch)
#   ./rltsc.sh play DIR [options]      a checkpoint played back in one process (rltsc_play: returns,
#                                      --frames DIR, --trace FILE), e.g. --episodes 10
#   ./rltsc.sh demo [roslaunch args]   short simulator session through ROS (random policy)
#   ./rltsc.sh test                    every test; last line "N passed, N failed"
#   ./rltsc.sh viz [roslaunch args]    the demo with rviz (installs rviz)
#   ./rltsc.sh bench                   simulator benchmark (core vs ROS Step)
#   ./rltsc.sh bench-learner [k=v ...] learner benchmark (updates/s, GFLOP/s per mode)
#   ./rltsc.sh bench-agent [args]      trainer env steps/s through ROS vs in-process, 1/2/4 sims
#   ./rltsc.sh plot RUN [RUN ...]      learning curves (PNG) + score table (Markdown) of run folders
#   ./rltsc.sh sweep CMD PROTOCOL ...  rltsc_sweep: plan | run --local -j N | submit --slurm | status | report
#   ./rltsc.sh resim BAG [BAG ...]     re-simulate recorded episodes, report the first difference
#   ./rltsc.sh task check FILE.yaml    check a task file (rltsc_task: check | from-urdf | list)
#   ./rltsc.sh format                  clang-format every C++ source in place (the test checks it)
#   ./rltsc.sh build                   install and build only
#   ./rltsc.sh shell                   a bash with the workspace sourced
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
BUILD="$ROOT/build"

# Debian 12 packages the project builds and runs with.
PACKAGES=(
  g++ cmake make pkg-config
  catkin catkin-tools ros-core-dev ros-core rosbash rosout ros-message-generation ros-message-runtime python3-setuptools
  python3-rostest python3-roslaunch python3-rosbag python3-rostopic python3-rosservice
  python3-rosnode python3-rosgraph python3-rosparam python3-matplotlib python3-yaml
  python3-rospy libroscpp-dev librosbag-dev librosbag-storage-dev libtf2-ros-dev libtf2-dev libtf2-msgs-dev
  libsensor-msgs-dev libgeometry-msgs-dev libstd-msgs-dev libstd-srvs-dev
  libcv-bridge-dev libdiagnostic-updater-dev libdiagnostic-msgs-dev python3-numpy
  python3-sensor-msgs python3-std-srvs python3-geometry-msgs python3-tf2-msgs python3-diagnostic-msgs
  libros-rosgraph-msgs-dev
  libmujoco-dev libqhull-dev libosmesa6-dev libpng-dev libyaml-cpp-dev
  libtorch-dev libdnnl-dev libopenblas0-pthread libopenblas-dev
  libgtest-dev googletest clang-format clang libclang-rt-14-dev
  slurmctld slurmd slurm-client munge
  python3-paramiko openssh-server openssh-client iproute2
)
VIZ_PACKAGES=(rviz)

log() { printf '[rltsc] %s\n' "$*" >&2; }

install_packages() {
  local missing=()
  for package in "$@"; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" \
      || missing+=("$package")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
}

# catkin_make with the workspace's fixed layout; extra arguments are make targets.
catkin_make_workspace() {
  # Debian's catkin tools run on /usr/bin/python3, not whatever python3 is first on PATH.
  (cd "$ROOT" && catkin_make --source . --build "$BUILD/catkin" \
      -DCATKIN_DEVEL_PREFIX="$BUILD/devel" -DPYTHON_EXECUTABLE=/usr/bin/python3 \
      -DCMAKE_BUILD_TYPE=Release -j"$(nproc)" "$@" >>"$BUILD/build.log" 2>&1) \
    || { tail -n 60 "$BUILD/build.log"; log "build failed; full log: $BUILD/build.log"; exit 1; }
}

build() {
  install_packages "${PACKAGES[@]}"
  log "building the catkin workspace in $BUILD"
  : >"$BUILD/build.log"
  catkin_make_workspace
  # catkin caches the environment at configure time; on a first build the
  # generated Python messages did not exist yet (PYTHONPATH cached empty, so
  # rostest scripts cannot import rltsc_msgs): configure once more.
  if grep -q "^export PYTHONPATH=''" "$BUILD/catkin/catkin_generated/setup_cached.sh" 2>/dev/null; then
    log "configuring once more: catkin's cached environment predates the generated messages"
    catkin_make_workspace --force-cmake
  fi
}

source_workspace() {
  set +u
  # shellcheck disable=SC1091
  source "$BUILD/devel/setup.bash"
  set -u
  export ROS_HOME="${ROS_HOME:-$BUILD/ros_home}"
  export PATH="/usr/bin:$PATH"  # Debian's python3 for roslaunch and friends
}

# The C++ sources git knows (or all under the packages), for clang-format.
cpp_sources() {
  (cd "$ROOT" && { git ls-files '*.cpp' '*.h' 2>/dev/null \
      || find rltsc_* -name '*.cpp' -o -name '*.h'; })
}

# clang-format check as one JUnit test case (.clang-format at the root).
format_check() {
  local results="$1" bad=()
  mkdir -p "$results/format"
  while read -r file; do
    clang-format --dry-run --Werror "$ROOT/$file" >/dev/null 2>&1 || bad+=("$file")
  done < <(cpp_sources)
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<testsuite name="format" tests="1" failures="'"$((${#bad[@]} > 0))"'">'
    echo '  <testcase classname="format" name="clang_format">'
    if [ ${#bad[@]} -gt 0 ]; then
      echo "    <failure message=\"not clang-formatted (./rltsc.sh format fixes it): ${bad[*]}\"/>"
    fi
    echo '  </testcase>'
    echo '</testsuite>'
  } >"$results/format/format-check.xml"
  if [ ${#bad[@]} -gt 0 ]; then log "not clang-formatted (./rltsc.sh format fixes it): ${bad[*]}"; fi
}

remote_session() {
  # Skipped, with the reason, where root or its namespaces are missing (the script probes).
  /usr/bin/python3 "$ROOT/tools/remote_session.py" --out "$BUILD/remote_session" \
    --junit "$1/remote_session/remote.xml" >&2 || true
}

# Each libFuzzer target for 30 s after its seeds and regressions, as JUnit cases.
fuzz_smoke() {
  local results="$1" junit="$1/fuzz/fuzz.xml"
  "$ROOT/tools/fuzz.sh" smoke "${RLTSC_FUZZ_SECONDS:-30}" "$junit" >&2 || true
  if [ ! -f "$junit" ]; then  # the build itself failed
    mkdir -p "$results/fuzz"
    printf '%s\n' '<?xml version="1.0" encoding="UTF-8"?>' '<testsuite name="fuzz" tests="1" failures="1">' \
      '  <testcase classname="fuzz" name="build"><failure message="tools/fuzz.sh build failed (build/fuzz.build.log)"/></testcase>' \
      '</testsuite>' >"$junit"
  fi
}

run_tests() {
  build
  catkin_make_workspace tests
  source_workspace
  local results="$BUILD/catkin/test_results"
  rm -rf "$results"
  format_check "$results"
  # package.xml dependencies against PACKAGES above, as one JUnit case
  /usr/bin/python3 "$ROOT/tools/check_dependencies.py" --junit "$results/dependencies/check.xml" >&2 || true
  # train_remote.launch against a second host in a network namespace (root only), as one JUnit case
  remote_session "$results"
  fuzz_smoke "$results"
  # make install into a temporary prefix; sim.launch + one Step and train.launch from it, as one JUnit case
  /usr/bin/python3 "$ROOT/tools/install_check.py" --junit "$results/install/install.xml" >&2 || true
  (cd "$BUILD/catkin" && make -j1 run_tests 2>&1 | tee "$BUILD/test.log" \
      | grep -E '^\[ *(RUN|OK|FAILED|PASSED) *\]|^\[ROSTEST\]|^\[Testcase|FAILURE|ERROR' || true)
  /usr/bin/python3 "$ROOT/.ci/count_results.py" "$results"
}

SIGINT_TIMEOUT_S="${RLTSC_SIGINT_TIMEOUT:-60}"
cmd="${1:-train}"
shift || true
mkdir -p "$BUILD"
case "$cmd" in
  build) build ;;
  train)
    # A short session by default; the user's args come later and win, and a
    # settings:= of theirs merges with these settings key by key.
    quickstart_settings="batch_size=128 eval_episodes=5"
    args=()
    for arg in "$@"; do
      case "$arg" in
        settings:=*) quickstart_settings+=" ${arg#settings:=}" ;;  # later keys win in the agent
        *) args+=("$arg") ;;
      esac
      [ "$arg" = "rviz:=true" ] && install_packages "${VIZ_PACKAGES[@]}"
    done
    build; source_workspace
    # Ctrl-C: the agent finishes its update, then writes the checkpoint (a full
    # pixel replay is ~2.2 GB, 1-7 s here); roslaunch's default 15 s is short.
    exec roslaunch --sigint-timeout="$SIGINT_TIMEOUT_S" "$ROOT/launch/train.launch" task:=cartpole_swingup mode:=rltsc env_steps:=10000 \
      output_dir:="$ROOT/runs/quickstart" "${args[@]}" settings:="$quickstart_settings" ;;
  train-local)
    build
    exec "$BUILD/devel/lib/rltsc_agent/rltsc_train" task=cartpole_swingup mode=rltsc \
      env_steps=10000 batch_size=128 eval_every=10000 eval_episodes=5 log_every=1000 \
      output_dir="$ROOT/runs/quickstart_local" "$@" ;;
  eval) build; source_workspace; exec roslaunch --sigint-timeout="$SIGINT_TIMEOUT_S" "$ROOT/launch/eval.launch" "$@" ;;
  play) build; exec "$BUILD/devel/lib/rltsc_agent/rltsc_play" "$@" ;;
  demo) build; source_workspace; exec roslaunch "$ROOT/launch/sim_demo.launch" "$@" ;;
  viz)
    install_packages "${VIZ_PACKAGES[@]}"
    build; source_workspace; exec roslaunch "$ROOT/launch/sim_demo.launch" rviz:=true "$@" ;;
  bench) build; source_workspace; exec roslaunch "$ROOT/launch/sim_bench.launch" "$@" ;;
  bench-learner) build; exec "$BUILD/devel/lib/rltsc_agent/rltsc_learner_bench" "$@" ;;
  bench-agent) build; source_workspace; exec roslaunch "$ROOT/launch/agent_bench.launch" "$@" ;;
  plot) build; exec /usr/bin/python3 "$ROOT/rltsc_tools/scripts/rltsc_plot" "$@" ;;
  sweep) build; exec /usr/bin/python3 "$ROOT/rltsc_tools/scripts/rltsc_sweep" "$@" ;;
  resim) build; exec "$BUILD/devel/lib/rltsc_tools/rltsc_resim" "$@" ;;
  task) build; exec "$BUILD/devel/lib/rltsc_sim/rltsc_task" "$@" ;;
  test) run_tests ;;
  format) install_packages clang-format; cpp_sources | (cd "$ROOT" && xargs clang-format -i) ;;
  shell) build; source_workspace; exec bash -i ;;
  *) sed -n '2,22p' "$0"; exit 2 ;;
esac
