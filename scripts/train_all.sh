#!/usr/bin/env bash
# Trains every shipped model and the ablation models, one after the other, on this machine's
# 2 cores (never in CI). Resumable: re-running continues unfinished runs from their checkpoints.
#
#   bash scripts/train_all.sh            # models/ (shipped) and models/ablation/
#
# Budgets: session 1 trained every model for 2200 steps (≈ 0.3 s per step of 64 on 2 cores);
# session 2 resumed all four to 6000 steps (a warm restart of the cosine schedule; Adam's
# moments are not checkpointed, so a resumed run warms up again over 100 steps); session 3
# resumed localization and rot6d (the stages of the default pipeline) to 10000 steps; session 4
# trained the localization net with a 3×3 second convolution (now the stage's shape, 41 % fewer
# FLOPs, the same accuracy) in one 10000-step run, kept the 5×5 one as ablation/localization_wide,
# and resumed rot6d to 16000 steps; session 5 resumed rot6d to 32000 steps with a wider training
# centre shift (--shift-sigma-px 8 from step 16000 on; before, the 5 px default; a fresh run of this
# line trains all its steps at 8 px) and localization to 18000 steps; session 6 resumed
# localization to 26000 steps and rot6d to 44000; session 7 resumed localization to 29000 and
# rot6d to 47000 (the squared-loss arms of the --loss comparison) and the quaternion and keypoint
# heads to 9000 steps at --shift-sigma-px 8 (a fresh run of those lines trains all their steps
# at 8 px); session 8 resumed rot6d to 60000, then towards 70000, stopped for time at 67500
# (lr 1.08e-4, the floor is 1e-4); session 9 resumed rot6d to 90000 (a fresh run of this line
# trains one 90000-step schedule). Since session 8 train flushes denormals (1.4-1.9x faster
# steps, docs/performance.md). Training restarts itself with OMP_WAIT_POLICY=PASSIVE (the data
# generator's core; see docs/performance.md).
# THREADS sets libtorch's threads (default 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"
cargo build --quiet --release -p hand_orientation_cli
bin=./target/release/hand_orientation

run() { # out steps seed args...
    local out=$1 steps=$2 seed=$3
    shift 3
    if [[ -f "${out%.ot}.train.json" ]] && grep -q "\"step\": ${steps}," "${out%.ot}.train.json"; then
        echo "done already: ${out}"
        return
    fi
    local resume=()
    [[ -f "${out%.ot}.train.json" ]] && resume=(--resume)
    echo "==> ${out} (${steps} steps, seed ${seed}) $*"
    "${bin}" train --out "${out}" --steps "${steps}" --seed "${seed}" --threads "${THREADS:-2}" "${resume[@]}" "$@"
}

# shipped models: batches of 64 samples
run models/localization.ot 29000 2 --stage localization
run models/pose_rot6d.ot 90000 3 --stage rot6d --shift-sigma-px 8
run models/pose_quaternion.ot 9000 1 --stage quaternion --shift-sigma-px 8
# the dense pose network: shipped after 65 + 50 minutes on a time schedule (models/README.md);
# this line trains the same number of steps on one step schedule
run models/pose_dense.ot 29604 3 --stage dense --shift-sigma-px 8 --loss distance
run models/pose_keypoint.ot 9000 4 --stage keypoint --shift-sigma-px 8

# ablations: both arms of each comparison at the same short budget (500 steps)
run models/ablation/pose_quaternion_ray.ot 500 11 --stage quaternion
run models/ablation/pose_quaternion_camera.ot 500 12 --stage quaternion --camera-relative
run models/ablation/pose_quaternion_clean.ot 500 13 --stage quaternion --clean
# (the localization ablations before session 4 have the 5×5 second convolution shipped then)
run models/ablation/localization_metric.ot 500 14 --stage localization --conv-kernels 5,5,3,3
run models/ablation/localization_fixed.ot 500 15 --stage localization --fixed-box --conv-kernels 5,5,3,3
# network width (speed, docs/performance.md): the 3×3 second convolution against the 5×5 one,
# at 500 steps and at the full budget (localization_wide was trained in the phases of
# models/localization.ot before session 4: 2200, 6000, 10000 steps)
run models/ablation/localization_narrow.ot 500 16 --stage localization --conv-kernels 5,3,3,3
run models/ablation/localization_wide.ot 10000 2 --stage localization --conv-kernels 5,5,3,3
# (the shipped net as it was at 10000 steps, before session 5 resumed it: the equal-budget arm)
run models/ablation/localization_narrow_10k.ot 10000 2 --stage localization --conv-kernels 5,3,3,3
echo "==> all trained"
