#!/usr/bin/env bash
# A screenshot of rviz showing the simulator + node (sim_demo.launch) under Xvfb, for the README.
#
#   bash scripts/rviz_screenshot.sh [docs/rviz.png] [seconds to wait, 25]
#
# Uses only what scripts/setup.sh installs: Xvfb writes its frame buffer to a file (-fbdir),
# scripts/xwd_to_png.py (with the project venv's hand_orientation.viz) turns it into a PNG.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(realpath -m "${1:-${root}/docs/rviz.png}")"
wait_s="${2:-25}"
source "${root}/scripts/env.sh"
tmp="$(mktemp -d)"
port=$((20000 + RANDOM % 20000))
display=":$((90 + RANDOM % 9))"
export ROS_MASTER_URI="http://127.0.0.1:${port}" ROS_HOSTNAME=127.0.0.1 ROS_HOME="${tmp}/ros" DISPLAY="${display}"
export LIBGL_ALWAYS_SOFTWARE=1
cleanup() { kill -INT -- "-${launch_pid:-0}" "-${core_pid:-0}" 2>/dev/null || true; sleep 2; kill -- "-${xvfb_pid:-0}" 2>/dev/null || true; rm -rf "${tmp}"; }
trap cleanup EXIT
setsid Xvfb "${display}" -screen 0 1280x800x24 -fbdir "${tmp}" >"${tmp}/xvfb.log" 2>&1 & xvfb_pid=$!
setsid roscore -p "${port}" >"${tmp}/core.log" 2>&1 & core_pid=$!
sleep 4
setsid roslaunch hand_orientation sim_demo.launch rate:=10 >"${tmp}/launch.log" 2>&1 & launch_pid=$!
sleep "${wait_s}"
mkdir -p "$(dirname "${out}")"
"${root}/.venv/bin/python" "${root}/scripts/xwd_to_png.py" "${tmp}/Xvfb_screen0" "${out}"
echo "wrote ${out}"
