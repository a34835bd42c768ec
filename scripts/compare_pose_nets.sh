#!/usr/bin/env bash
# Equal-budget comparison of the two pose network designs, each trained from scratch:
#   rot6d  the holistic shape (convolutions, two fully connected layers, 6-D rotation);
#   dense  every crop cell votes for every joint, the orientation aligned to the voted palm.
# Both train side by side for the same wall-clock minutes (one libtorch thread and one data
# thread each, so the two cores are shared alike), on the same data stream (seed 3, centre
# shift sigma 8 px), with the cosine schedule run over the minutes (--time-schedule). Each is
# then evaluated beside the shipped localization net on the validation seed 3000000 (500
# samples), which chose nothing else; the report's seed 1000000 is not used.
#
# The rule, fixed before the runs: the design with the lower end-to-end mean orientation
# error (thesis metric) wins.
#
#   bash scripts/compare_pose_nets.sh [OUT_DIR]      (MINUTES=65 by default)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(realpath -m "${1:-/tmp/pose_comparison}")"
minutes="${MINUTES:-65}"
bin="${root}/target/release/hand_orientation"
[[ -x "${bin}" ]] || { echo "build first: cargo build --release -p hand_orientation_cli" >&2; exit 1; }

common=(--steps 1000000 --seed 3 --threads 1 --shift-sigma-px 8 --minutes "${minutes}" --time-schedule)
for arm in rot6d dense; do
    mkdir -p "${out}/${arm}"
    cp "${root}/models/localization.ot" "${root}/models/localization.json" "${out}/${arm}/"
done
echo "training both designs for ${minutes} min side by side (logs: ${out}/*/train.log)"
"${bin}" train --stage rot6d --out "${out}/rot6d/pose_rot6d.ot" "${common[@]}" >"${out}/rot6d/train.log" 2>&1 &
rot6d=$!
"${bin}" train --stage dense --out "${out}/dense/pose_dense.ot" "${common[@]}" --loss distance >"${out}/dense/train.log" 2>&1 &
dense=$!
wait "${rot6d}" "${dense}"

for arm in rot6d dense; do
    "${bin}" eval --models "${out}/${arm}" --json "${out}/${arm}/val.json" --samples 500 --seed 3000000 --skip-ablations
done
python3 - "${out}" <<'EOF'
import json, sys
out = sys.argv[1]
rows = {}
for arm in ("rot6d", "dense"):
    d = json.load(open(f"{out}/{arm}/val.json"))
    steps = d["models"][arm]["steps"]
    e2e = d["end_to_end"][arm]
    rows[arm] = (e2e["mean_deg"], e2e["median_deg"], d["orientation"][arm]["shift_0"]["mean_deg"], d["orientation"][arm]["shift_12"]["mean_deg"], steps)
print("design  end-to-end mean / median   @0 px   @12 px   steps")
for arm, (m, med, s0, s12, steps) in rows.items():
    print(f"{arm:6}  {m:8.2f} / {med:6.2f}      {s0:6.2f}   {s12:6.2f}   {steps}")
winner = min(rows, key=lambda a: rows[a][0])
print(f"winner by the rule (lower end-to-end mean): {winner}")
EOF
