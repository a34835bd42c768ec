#!/usr/bin/env bash
# README command (a): install what is missing, then run the main job on the shipped defaults.
#
#   bash scripts/demo.sh
#
# The main job grows with the project (issue #5 makes it the replay of the shipped demo bag).
# Today: `hand_orientation doctor` (measures libtorch's BLAS speed, checks ROS and the hand
# mesh, runs the preprocessing chain), then `hand_orientation synth` renders 12 labelled noisy
# frames into out/demo (depth PNGs, labels.jsonl, preview.png).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"

bash scripts/setup.sh
cargo build --quiet --release -p hand_orientation_cli
./target/release/hand_orientation doctor
./target/release/hand_orientation synth --frames 12 --seed 1 --out out/demo
