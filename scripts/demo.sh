#!/usr/bin/env bash
# README command (a): install what is missing, then run the main job on the shipped defaults.
#
#   bash scripts/demo.sh
#
# The main job grows with the project (issue #5 makes it the replay of the shipped demo bag).
# Today it is `hand_orientation doctor`: it measures libtorch's BLAS speed, checks ROS and the
# hand mesh, and runs the preprocessing chain on a rendered scene.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"

bash scripts/setup.sh
cargo run --quiet --release -p hand_orientation_cli -- doctor
