#!/usr/bin/env python3
"""How much the pose stage and the depth check know about a hand's side: a diagnosis for
deciding the side by evidence, on the validation seed and on the real SR305 frames.

    .venv/bin/python scripts/side_evidence.py --frames 60

Simulated (validation seeds 3 000 000 +, `render_people`, two people, per profile): each true
hand is estimated at its true centre twice, as its own side and as the other; printed is the
share of hands where the own side's answer has the larger check margin, the larger vote
confidence, the lower check cost, and the larger sum of margin (mm) and 10 × vote confidence.
Real (data/real_sr305/, the labelled right hand of each frame): every hand the detector
publishes within 10 cm of the labelled centre, with its side, confidence and margin.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import hand_orientation as ho

sys.path.insert(0, str(Path(__file__).resolve().parent))
from real_frames import REAL_CAMERA, labelled_centre, labelled_pixels, real_frames  # noqa: E402


def simulated(est, sensor, frames):
    rows = []
    for seed in range(3_000_000, 3_000_000 + frames):
        depth, labels = ho.render_people(seed, people=2, sensor=sensor, t=seed * 0.37 % 5)
        cam = labels["camera"]
        for h in labels["hands"]:
            other = "left" if h["side"] == "right" else "right"
            c = np.asarray(h["center"])
            own, swapped = est.estimate(depth, cam, [ho.Hand(h["side"], c), ho.Hand(other, c)])
            if own.ok and swapped.ok:
                rows.append([own.check_margin_mm, swapped.check_margin_mm, own.vote_confidence,
                             swapped.vote_confidence, own.check_cost_mm, swapped.check_cost_mm])
    r = np.array(rows)
    print(f"{sensor}: {len(r)} hands; the own side has the larger margin in {np.mean(r[:, 0] > r[:, 1]):.1%}, "
          f"the larger vote confidence in {np.mean(r[:, 2] > r[:, 3]):.1%}, the lower cost in "
          f"{np.mean(r[:, 4] < r[:, 5]):.1%}, the larger margin + 10 x votes in "
          f"{np.mean(r[:, 0] + 10 * r[:, 2] > r[:, 1] + 10 * r[:, 3]):.1%}")


def real(est):
    labels = labelled_pixels()
    for name, depth in real_frames():
        centre = labelled_centre(depth, REAL_CAMERA, labels[name])
        for r in est.estimate(depth, REAL_CAMERA, track=False):
            if r.ok and centre is not None and np.linalg.norm(np.asarray(r.center) - centre) < 0.10:
                print(f"  {name}: {r.side:5} (truth right), confidence {r.confidence:.2f}, "
                      f"margin {r.check_margin_mm:+.1f} mm, vote confidence {r.vote_confidence:.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=60, help="simulated frames per profile")
    ap.add_argument("--sensors", default="kinect,d435")
    args = ap.parse_args()
    est = ho.Estimator()
    for sensor in args.sensors.split(","):
        simulated(est, sensor, args.frames)
    print("real SR305 frames, the detector's hands at the labelled one:")
    real(est)


if __name__ == "__main__":
    main()
