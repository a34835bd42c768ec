#!/usr/bin/env bash
# Starts the node beside the simulator, lets it stream, stops it with a signal, N times, and
# prints each stop's exit status and how long it took, then how many exited with status 0.
#
#   bash scripts/stop_cycles.sh [detector|tracker] [N] [INT|TERM] [SECONDS]
#
# detector: a camera-only node (`_hands_from:=detector`) beside three simulated people without a
# tracker; tracker: the node on the simulated tracker's two people. The simulator renders at
# 30 Hz; each node is stopped SECONDS (6) after it has set up its camera and streams. Runs a roscore of its own on a free
# port and stops everything it started. Needs the release binaries (scripts/setup.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"
mode="${1:-detector}"
n="${2:-20}"
sig="${3:-INT}"
seconds="${4:-6}"
case "${mode}" in
    detector) sim_params=(_rate:=30 _people:=3 _tracker:=false) ;;
    tracker) sim_params=(_rate:=30 _people:=2) ;;
    *) echo "mode must be detector or tracker, not ${mode}" >&2; exit 2 ;;
esac
set +u
# shellcheck disable=SC1091
source scripts/env.sh >/dev/null
set -u
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
export ROS_MASTER_URI="http://127.0.0.1:${port}"
logs="$(mktemp -d)"
roscore -p "${port}" >"${logs}/roscore.log" 2>&1 &
core=$!
sim=""
cleanup() {
    [[ -n "${sim}" ]] && kill -INT "${sim}" 2>/dev/null && wait "${sim}" 2>/dev/null
    kill -INT "${core}" 2>/dev/null && wait "${core}" 2>/dev/null
    rm -rf "${logs}"
}
trap cleanup EXIT
sleep 4
rosrun hand_orientation hand_orientation_sim "${sim_params[@]}" >"${logs}/sim.log" 2>&1 &
sim=$!
sleep 2
clean=0
for i in $(seq 1 "${n}"); do
    target/release/hand_orientation_node "_hands_from:=${mode}" \
        depth/image_raw:=/camera/depth/image_raw depth/camera_info:=/camera/depth/camera_info \
        __name:=hand_orientation >"${logs}/node.log" 2>&1 &
    node=$!
    # streaming: the node has set up its cameras (at most 60 s), then SECONDS more
    for _ in $(seq 1 600); do
        grep -q "depth from" "${logs}/node.log" 2>/dev/null && break
        kill -0 "${node}" 2>/dev/null || break
        sleep 0.1
    done
    sleep "${seconds}"
    start=$(date +%s.%N)
    kill "-${sig}" "${node}"
    # a node that does not exit within 30 s is killed and counts as not clean
    (sleep 30; kill -KILL "${node}" 2>/dev/null) &
    guard=$!
    status=0
    wait "${node}" || status=$?
    kill "${guard}" 2>/dev/null || true
    took=$(python3 -c "import time; print(f'{time.time() - ${start}:.2f}')")
    echo "stop ${i}: exit ${status} after ${took} s"
    if [[ "${status}" -eq 0 ]]; then
        clean=$((clean + 1))
    else
        tail -n 5 "${logs}/node.log"
    fi
done
echo "${mode}, SIG${sig}: ${clean} of ${n} stops exited with status 0"
