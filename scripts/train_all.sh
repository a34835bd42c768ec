#!/usr/bin/env bash
# Trains every shipped model and the ablation models, one after the other, on this machine's
# 2 cores (never in CI). Resumable: re-running continues unfinished runs from their checkpoints.
#
#   bash scripts/train_all.sh            # models/ (shipped) and models/ablation/
#
# Each line trains one model on one cosine schedule of the given steps (the shipped rot6d and
# dense heads were trained in warm restarts of theirs, models/SELECTION.md; one schedule of the same
# length is how a fresh run reproduces them). Training restarts itself with OMP_WAIT_POLICY=PASSIVE
# (the data generator's core; docs/performance.md). About 14 hours on 2 cores.
# THREADS sets libtorch's threads (default 2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"
cargo build --quiet --release -p hand_orientation_cli
bin=./target/release/hand_orientation

run() { # out steps seed args...
    local out=$1 steps=$2 seed=$3
    shift 3
    local done_steps=0
    [[ -f "${out%.ot}.train.json" ]] && done_steps=$(grep -o '"step": [0-9]*' "${out%.ot}.train.json" | grep -o '[0-9]*$')
    if ((done_steps >= steps)); then
        echo "done already: ${out} (${done_steps} steps)"
        return
    fi
    local resume=()
    [[ -f "${out%.ot}.train.json" ]] && resume=(--resume)
    echo "==> ${out} (${steps} steps, seed ${seed}) $*"
    "${bin}" train --out "${out}" --steps "${steps}" --seed "${seed}" --threads "${THREADS:-2}" "${resume[@]}" "$@"
}

# shipped models: batches of 64 samples
run models/localization.ot 29000 2 --stage localization
# then trained on for 100 minutes on every sensor profile (models/SELECTION.md): a fresh run
# reproduces it as a schedule of its steps on the mixture
run models/localization.ot 48073 2 --stage localization --sensors all --restart-schedule --lr 1e-3
# the published pair: upright boxes, then fine-tuned on boxes turned to the hand's principal
# axis (--align) in three warm restarts of the schedule
run models/pose_rot6d.ot 90000 3 --stage rot6d --shift-sigma-px 8
run models/pose_rot6d.ot 99244 3 --stage rot6d --shift-sigma-px 8 --align principal-axis --restart-schedule --lr 5e-4
run models/pose_rot6d.ot 104550 3 --stage rot6d --shift-sigma-px 8 --align principal-axis --restart-schedule --lr 3e-4
run models/pose_rot6d.ot 110334 3 --stage rot6d --shift-sigma-px 8 --align principal-axis --restart-schedule --lr 3e-4
run models/pose_quaternion.ot 9000 1 --stage quaternion --shift-sigma-px 8
# the dense net: 16,24,40,40,48 channels to step 110 745 (build/train), then widened to
# 16,32,64,64,80 (the same function at first, train --widen-from) and trained on in four warm
# restarts, then a fifth with the rotation loss, a sixth with its weight doubled, a seventh
# and an eighth on the wrist-weighted palm fit
narrow=build/train/pose_dense_narrow.ot
run "${narrow}" 91716 3 --stage dense --shift-sigma-px 8 --loss distance
run "${narrow}" 100333 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 1e-3
run "${narrow}" 105343 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 6e-4
run "${narrow}" 110745 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 6e-4
widen=()
[[ -f models/pose_dense.train.json ]] || widen=(--widen-from "${narrow}" --conv-channels 16,32,64,64,80)
run models/pose_dense.ot 127250 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 6e-4 "${widen[@]}"
run models/pose_dense.ot 148003 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 5e-4
run models/pose_dense.ot 173844 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 4e-4
run models/pose_dense.ot 196298 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4
run models/pose_dense.ot 216374 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4 --rotation-weight 0.1
# the shipped net trained the sixth restart on the unweighted palm fit and got its wrist weight
# after it (models/SELECTION.md); a fresh run trains it on the weighted fit it publishes with
run models/pose_dense.ot 236674 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4 --rotation-weight 0.2 --palm-fit-weights 8,1,1,1,1,1,1,1,1
run models/pose_dense.ot 259274 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4 --rotation-weight 0.2
run models/pose_dense.ot 272985 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4 --rotation-weight 0.2
# then on every sensor profile (models/SELECTION.md): 100 minutes on the mixture, then with half
# and then seven tenths of the scenes from the default distribution
run models/pose_dense.ot 279991 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 3e-4 --rotation-weight 0.2 --sensors all
run models/pose_dense.ot 295693 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 2e-4 --rotation-weight 0.2 --sensors all --default-scenes 0.5
run models/pose_dense.ot 299864 3 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 1e-4 --rotation-weight 0.2 --sensors all --default-scenes 0.7
# the dense net's variant for the active-stereo cameras: the dense net above trained on in one
# more warm restart on the RealSense D400 profiles alone (models/SELECTION.md)
if [[ ! -f models/pose_dense.stereo.train.json ]]; then
    for ext in ot json train.json; do cp "models/pose_dense.${ext}" "models/pose_dense.stereo.${ext}"; done
    head -1 models/pose_dense.loss.csv >models/pose_dense.stereo.loss.csv
fi
run models/pose_dense.stereo.ot 309739 5 --stage dense --shift-sigma-px 8 --loss distance --align principal-axis --restart-schedule --lr 2e-4 --rotation-weight 0.2 --sensors d415,d435,d455
run models/pose_keypoint.ot 9000 4 --stage keypoint --shift-sigma-px 8

# the hand detector, trained by wall-clock on one thread beside other work (models/SELECTION.md:
# 18 516 steps in five runs; the fourth was stopped after 16 of its 105 minutes, the fifth
# resumed it), then its threshold set to the sweep's best on the validation seed
# (`eval-detector --seed 3000000`: 0.30 in models/detector.json)
if [[ ! -f models/detector.train.json ]]; then
    "${bin}" train-detector --out models/detector.ot --minutes 75 --seed 1
    for minutes in 35 100 105 88; do
        "${bin}" train-detector --out models/detector.ot --resume --minutes "${minutes}" --lr 1e-3 --threads 1
    done
fi

# ablations: both arms of each comparison at the same short budget (500 steps)
run models/ablation/pose_quaternion_ray.ot 500 11 --stage quaternion
run models/ablation/pose_quaternion_camera.ot 500 12 --stage quaternion --camera-relative
run models/ablation/pose_quaternion_clean.ot 500 13 --stage quaternion --clean
# (the localization box ablations have a 5×5 second convolution)
run models/ablation/localization_metric.ot 500 14 --stage localization --conv-kernels 5,5,3,3
run models/ablation/localization_fixed.ot 500 15 --stage localization --fixed-box --conv-kernels 5,5,3,3
# network width (speed, docs/performance.md): the 3×3 second convolution against the 5×5 one,
# at 500 steps and at 10000
run models/ablation/localization_narrow.ot 500 16 --stage localization --conv-kernels 5,3,3,3
run models/ablation/localization_wide.ot 10000 2 --stage localization --conv-kernels 5,5,3,3
run models/ablation/localization_narrow_10k.ot 10000 2 --stage localization --conv-kernels 5,3,3,3
echo "==> all trained"
