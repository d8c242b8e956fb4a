#!/usr/bin/env bash
# The GPU check: the ROS-free cores on a machine with an NVIDIA GPU, CUDA and
# PyTorch (its libtorch) but no ROS and no Debian packages of ours.
#
#   tools/gpu_check.sh prepare          here (Debian 12, network to Debian's
#                                       mirror): download the .debs the cores
#                                       need into .gpu_deps/ (git-ignored)
#   tools/gpu_check.sh run [OUT] [MIN]  there, from the repository root, with
#                                       .gpu_deps carried: build, bench,
#                                       render, train, test; figures to OUT
#                                       (default runs/gpu_check); MIN caps the
#                                       training's minutes (default 3)
#   tools/gpu_check.sh api-check [SUITE] here, before a device call: every
#                                       translation unit of rltsc_agent/core
#                                       compiled (syntax only) against the
#                                       libtorch headers of a newer Debian
#                                       (SUITE, default trixie: libtorch 2.6;
#                                       sid: 2.14, C++20), at the standard
#                                       those headers ask for, since the GPU
#                                       machine's PyTorch is 2.11 and Debian
#                                       12's libtorch is 1.13
#
# What run does, in this order (the device tool's calls last at most 10
# minutes: the figures first, the tests last), each step logged to one of
# seven files in OUT (summary.txt, configure, build, bench, render, train,
# tests .log; the device tool returns at most 8) and summarised in
# OUT/summary.txt as it goes (a step that fails is recorded, the next runs):
#  1. unpacks the .debs: the GL loaders (libglvnd, EGL, OpenGL) into / as
#     the device notes require, MuJoCo, yaml-cpp, libpng, GoogleTest and the
#     GL headers into a private prefix;
#  2. builds rltsc_agent/core (with rltsc_sim/core) against PyTorch's
#     libtorch (torch.utils.cmake_prefix_path), rendering with EGL, with both
#     cores' unit tests;
#  3. runs the learner bench on the GPU at batch 128 and 512 (rltsc, curl),
#     beside the GPU's own fp32/bf16 8192^3 product rates, each row with
#     its update timed part by part (sections=1);
#  4. renders every task with EGL through rltsc_rollout and prints frames/s;
#  5. trains rltsc on cartpole_swingup with device=cuda for 20k environment
#     steps (or MIN minutes, whichever ends first) and prints updates/s;
#  6. runs the simulator tests (EGL rendering) and the learner tests with
#     RLTSC_TEST_DEVICE=cuda.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEBS="$ROOT/.gpu_deps"

# Runtime GL pieces (into / on the GPU machine) and build-time packages (into
# a private prefix). Debian 12's names; MuJoCo's own shared-library needs
# follow libmujoco2.2.2's Depends.
GL_PACKAGES=(libglvnd0 libegl1 libopengl0 libgl1 libglx0 libgles2)
BUILD_PACKAGES=(libmujoco2.2.2 libmujoco-dev libccd2 liblodepng0 libqhull-r8.0 libtinyxml2-9
  libyaml-cpp0.7 libyaml-cpp-dev libpng16-16 libpng-dev zlib1g-dev libgtest-dev libegl-dev libgl-dev
  libglvnd-dev libglx-dev libopengl-dev)

prepare() {
  command -v apt-get >/dev/null || { echo "gpu_check: prepare needs apt-get (Debian 12)" >&2; exit 1; }
  rm -rf "$DEBS"
  mkdir -p "$DEBS/gl" "$DEBS/build"
  (cd "$DEBS/gl" && apt-get download "${GL_PACKAGES[@]}") || exit 1
  (cd "$DEBS/build" && apt-get download "${BUILD_PACKAGES[@]}") || exit 1
  du -sh "$DEBS"
  echo "gpu_check: carry .gpu_deps (and nothing built here); on the GPU machine: tools/gpu_check.sh run \$OUT"
}

run() {
  local out="${1:-$ROOT/runs/gpu_check}" minutes="${2:-3}"
  mkdir -p "$out"
  local summary="$out/summary.txt" prefix=/tmp/rltsc_gpu_deps build=/tmp/rltsc_gpu_build
  : >"$summary"
  note() { echo "$*" | tee -a "$summary"; }
  step() {  # step LOG NAME COMMAND...: runs, appends to OUT/LOG.log, records the exit status
    local log="$out/$1.log" name="$2"
    shift 2
    local start=$SECONDS
    echo "== $name: $*" >>"$log"
    "$@" >>"$log" 2>&1
    local status=$?
    note "step $name: exit $status in $((SECONDS - start)) s ($(basename "$log"))"
    return $status
  }
  rm -f "$out"/{configure,build,bench,render,train,tests}.log
  [ -d "$DEBS/gl" ] && [ -d "$DEBS/build" ] || { note "no .gpu_deps: run 'tools/gpu_check.sh prepare' here and carry it"; exit 1; }
  note "gpu_check $(date -Is) on $(hostname)"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>&1 | sed 's/^/gpu: /' | tee -a "$summary"
  python3 -c 'import torch; print("torch", torch.__version__, "cuda", torch.version.cuda, "available", torch.cuda.is_available())' 2>&1 | tee -a "$summary"

  # 1. packages
  for deb in "$DEBS"/gl/*.deb; do dpkg -x "$deb" /; done
  ldconfig
  rm -rf "$prefix"
  for deb in "$DEBS"/gl/*.deb "$DEBS"/build/*.deb; do dpkg -x "$deb" "$prefix"; done
  local libdir="$prefix/usr/lib/x86_64-linux-gnu"
  # Debian's MuJoCo target names qhull's system header folder, which CMake
  # requires to exist: point it into the prefix.
  mkdir -p "$prefix/usr/include/libqhull_r"
  sed -i "s#/usr/include/libqhull_r/#$prefix/usr/include/libqhull_r/#" "$libdir"/cmake/mujoco/*.cmake
  export LD_LIBRARY_PATH="$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  # NVIDIA's EGL vendor file where the driver is mounted (device notes).
  local vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
  [ -f "$vendor" ] && export __EGL_VENDOR_LIBRARY_FILENAMES="$vendor"
  local torch_cmake
  # RLTSC_TORCH_CMAKE: another libtorch's CMake folder (to try the script on a CPU machine).
  torch_cmake="${RLTSC_TORCH_CMAKE:-$(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)')}" ||
    { note "no PyTorch"; exit 1; }

  # 2. build (Ninja where there is one; every target that can build does)
  local generator=() keep_going=(-k)
  command -v ninja >/dev/null && generator=(-G Ninja) && keep_going=(-k 0)
  # The models and configs from the source tree, whatever the build layout.
  export RLTSC_MJCF_DIR="$ROOT/rltsc_sim/mjcf" RLTSC_CONFIG_DIR="$ROOT/config"
  rm -rf "$build"
  step configure configure cmake -S "$ROOT/rltsc_agent/core" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$torch_cmake;$prefix/usr;$libdir/cmake" \
    -DCMAKE_LIBRARY_PATH="$libdir" -DCMAKE_INCLUDE_PATH="$prefix/usr/include" \
    -DGTEST_ROOT="$prefix/usr" -DRLTSC_SIM_RENDER=egl \
    -DRLTSC_SIM_CORE_TESTS=ON -DRLTSC_AGENT_CORE_TESTS=ON || { note "configure failed: see configure.log"; exit 1; }
  step build build cmake --build "$build" -j "$(nproc)" -- "${keep_going[@]}"

  # 3. learner bench on the GPU
  if [ -x "$build/rltsc_learner_bench" ]; then
    step bench bench "$build/rltsc_learner_bench" device=cuda updates=30 batches=128,512 modes=rltsc,curl sections=1
    grep -vE '^== ' "$out/bench.log" | tee -a "$summary"
  fi

  # 4. EGL rendering, frames/s per task (random actions, 84x84)
  if [ -x "$build/rltsc_sim_core/rltsc_rollout" ]; then
    for task in cartpole_swingup finger_spin reacher_easy cheetah_run walker_walk ball_in_cup_catch; do
      step render "render $task" "$build/rltsc_sim_core/rltsc_rollout" --task "$task" --episodes 2 --render --backend egl
      grep -E 'frames/s' "$out/render.log" | tail -n 1 | sed "s/^/render $task: /" | tee -a "$summary"
    done
  fi

  # 5. a short rltsc training on the GPU (its run folder, with its
  # checkpoint at the end, stays out of OUT)
  if [ -x "$build/rltsc_train" ]; then
    rm -rf /tmp/rltsc_gpu_train
    step train train timeout "$((minutes * 60))" "$build/rltsc_train" task=cartpole_swingup mode=rltsc device=cuda \
      batch_size=128 env_steps=20000 eval_every=10000 eval_episodes=5 checkpoint_every=0 log_every=1000 \
      output_dir=/tmp/rltsc_gpu_train
    grep -E 'updates/s' "$out/train.log" | tail -n 3 | sed 's/^/train: /' | tee -a "$summary"
  fi

  # 6. unit tests (gtest's own summary lines go to the summary)
  local sim_test="$build/rltsc_sim_core/rltsc_sim_core_test" agent_test="$build/rltsc_agent_core_test"
  if [ -x "$sim_test" ]; then
    step tests "simulator tests (EGL)" "$sim_test"
    grep -E '^\[  (PASSED|FAILED) ' "$out/tests.log" | sed 's/^/simulator tests: /' | tee -a "$summary"
  fi
  if [ -x "$agent_test" ]; then
    step tests "learner tests (cuda)" env RLTSC_TEST_DEVICE=cuda "$agent_test"
    grep -E '^\[  (PASSED|FAILED) ' "$out/tests.log" | tail -n 2 | sed 's/^/learner tests (cuda): /' | tee -a "$summary"
  fi
  note "gpu_check done $(date -Is)"
}

# The device call is one try: an API that PyTorch 2.x dropped (c10::guts::to_string,
# once) would fail its build there. Debian's mirror has newer libtorch headers.
api_check() {
  local suite="${1:-trixie}" work=/tmp/rltsc_torch_api
  command -v apt-get >/dev/null || { echo "gpu_check: api-check needs apt-get (Debian)" >&2; exit 1; }
  rm -rf "$work"
  mkdir -p "$work/lists/partial" "$work/cache/archives/partial" "$work/root" "$work/errors"
  echo "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian $suite main" \
    >"$work/sources.list"
  local apt=(-oDir::Etc::SourceList="$work/sources.list" -oDir::Etc::SourceParts=/dev/null
    -oDir::State::Lists="$work/lists" -oDir::Cache="$work/cache" -oAPT::Sandbox::User=root)
  apt-get "${apt[@]}" -qq update || { echo "gpu_check: no package lists for '$suite'" >&2; exit 1; }
  (cd "$work" && apt-get "${apt[@]}" -qq download libtorch-dev) || exit 1
  dpkg -x "$work"/libtorch-dev_*.deb "$work/root"
  local include="$work/root/usr/include"
  local version
  version="$(sed -n 's/^#define TORCH_VERSION_\(MAJOR\|MINOR\|PATCH\) //p' \
    "$include/torch/csrc/api/include/torch/version.h" "$include/torch/headeronly/version.h" 2>/dev/null |
    head -n 3 | paste -sd.)"
  # The standard the headers ask for, as the core's CMake picks it
  # (cmake/torch_cxx_standard.cmake): C++20 from PyTorch 2.12 on.
  local standard
  standard="$(sed -n 's/^#error C++\([0-9]*\) or later compatible compiler is required to use ATen.*/\1/p' \
    "$include/ATen/ATen.h" | head -n 1)"
  [ "${standard:-0}" -ge 17 ] 2>/dev/null || standard=17
  echo "gpu_check: rltsc_agent/core against libtorch $version ($suite's headers), C++$standard"
  export GPU_CHECK_INCLUDE="$include" GPU_CHECK_ERRORS="$work/errors" GPU_CHECK_ROOT="$ROOT" \
    GPU_CHECK_STD="gnu++$standard"
  # The flags of the catkin build, with the newer headers in place of /usr/include/torch.
  find "$ROOT"/rltsc_agent/core/{src,tools,bench,test} -name '*.cpp' | sort |
    xargs -P "$(nproc)" -I{} bash -c '
      f="$1"
      if g++ -fsyntax-only -std="$GPU_CHECK_STD" -fopenmp -D_GLIBCXX_USE_CXX11_ABI=1 -DNDEBUG -Wall -Wextra \
          -DRLTSC_AGENT_TEST_DATA_DIR="\"x\"" -I "$GPU_CHECK_ROOT/rltsc_agent/core/include" \
          -I "$GPU_CHECK_ROOT/rltsc_sim/core/include" -isystem /usr/include/libqhull_r \
          -isystem "$GPU_CHECK_INCLUDE" -isystem "$GPU_CHECK_INCLUDE/torch/csrc/api/include" "$f" \
          2>"$GPU_CHECK_ERRORS/$(basename "$f").log"; then
        echo "ok   ${f#$GPU_CHECK_ROOT/}"
      else
        echo "FAIL ${f#$GPU_CHECK_ROOT/} ($GPU_CHECK_ERRORS/$(basename "$f").log)"
        grep -m 3 "error" "$GPU_CHECK_ERRORS/$(basename "$f").log" | sed "s/^/     /"
      fi' _ {} | tee "$work/results"
  local passed failed
  passed=$(grep -c '^ok' "$work/results")
  failed=$(grep -c '^FAIL' "$work/results")
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}

case "${1:-}" in
  prepare) prepare ;;
  run) shift; run "$@" ;;
  api-check) shift; api_check "$@" ;;
  *) sed -n '2,41p' "$0"; exit 2 ;;
esac
