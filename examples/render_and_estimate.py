#!/usr/bin/env python3
"""Notebook-style walk through: render a synthetic scene, estimate the hand, compare with the
truth, and save a close-up with the predicted (thick) and true (thin) hand axes.

    .venv/bin/python examples/render_and_estimate.py [--seed 3] [--out out/example.png]
"""

import argparse

import hand_orientation as ho
from hand_orientation.viz import hand_closeup, save_png


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--out", default="out/example.png")
    args = p.parse_args()

    depth, labels = ho.render_scene(seed=args.seed)  # float32 metres, NaN = no reading
    estimator = ho.Estimator()  # the shipped models, default head
    guess = ho.Hand(labels["side"], labels["tracker_guess"])  # what a tracker would give
    [hand] = estimator.estimate(depth, labels["camera"], [guess])
    if not hand.ok:
        raise SystemExit(f"no estimate: {hand.error}")
    error = ho.orientation_error_deg(hand.rotation.tolist(), labels["rotation"])
    print(f"{labels['side']} hand, pose {labels['pose_class']}, {labels['center'][2]:.2f} m away")
    print(f"  centre    {hand.center.round(3)} m  (true {[round(v, 3) for v in labels['center']]})")
    print(f"  quaternion (x, y, z, w) {tuple(round(v, 3) for v in hand.quaternion)}  (true {tuple(round(v, 3) for v in labels['quaternion'])})")
    print(f"  error {error:.1f}° (thesis metric), confidence {hand.confidence:.2f}, heads disagree by {hand.disagreement_deg:.1f}°")
    import os

    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    save_png(args.out, hand_closeup(depth, labels["camera"], labels["center"], [hand.rotation, labels["rotation"]]))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
