#!/usr/bin/env bash
# README command (a): install what is missing, then run the main job on the shipped defaults:
# the shipped demo bag (two simulated people, four hands, with ground truth) replayed through
# the estimator with the shipped models, no roscore needed.
#
#   bash scripts/demo.sh
#
# Prints per-frame results and the accuracy against the bag's ground truth; writes
# out/demo/replay.json and out/demo/replay.bag (the input plus our hands, tf and markers).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"

bash scripts/setup.sh
./target/release/hand_orientation doctor
mkdir -p out/demo
./target/release/hand_orientation replay bags/demo.bag --json out/demo/replay.json --out-bag out/demo/replay.bag
