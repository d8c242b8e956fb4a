#!/usr/bin/env bash
# The long chaos session: a ROS training session (sac_state, cartpole, two
# training simulators) during which rltsc_chaos SIGKILLs a random simulator
# every 15-40 s (20 times), the recorder once and the agent once between
# checkpoints (then resumes it); prints the figures and writes OUT/chaos.json.
#
#   tools/chaos.sh [OUT] [rltsc_chaos options, e.g. --kills 40 --env-steps 400000]
#
# Needs the workspace built (./rltsc.sh build). Exit status: rltsc_chaos's.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(mkdir -p "${1:-$ROOT/runs/chaos}" && cd "${1:-$ROOT/runs/chaos}" && pwd)"
shift || true
set +u
# shellcheck disable=SC1091
source "$ROOT/build/devel/setup.bash"
set -u
export ROS_HOME="${ROS_HOME:-$ROOT/build/ros_home}" PATH="/usr/bin:$PATH"
# A master of its own (port 11511): a session on the default port keeps running undisturbed.
port="${RLTSC_CHAOS_PORT:-11511}"
export ROS_MASTER_URI="http://localhost:$port"
roslaunch -p "$port" "$ROOT/launch/chaos.launch" output_dir:="$out" >"$out/launch.log" 2>&1 &
launch=$!
trap 'kill -INT $launch 2>/dev/null; wait $launch 2>/dev/null || true' EXIT
status=0
rosrun rltsc_agent rltsc_chaos --output-dir "$out" --report "$out/chaos.json" "$@" || status=$?
exit $status
