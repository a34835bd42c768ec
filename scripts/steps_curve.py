#!/usr/bin/env python3
"""The rot6d head's error against its training steps, and what the trend extrapolates to.

    python3 scripts/steps_curve.py --out /tmp/steps_curve      # ≈ 1 min per model on 2 cores

Every shipped version of models/pose_rot6d.ot is in this repository's history (the head was
resumed from one session to the next). Each is taken out of git into its own folder beside the
current localization net and the current quaternion and keypoint heads, and evaluated on the
same held-out seed with `hand_orientation eval --skip-ablations --views 1`, so that only the
rot6d head differs from one row to the next. The seed (5 000 000 by default) was never used to
choose a model: the validation seed 3 000 000 chose them, the report's 1 000 000 reports them.

Prints a Markdown table, then a least-squares line `error = a + b·log2(steps)` through the
models from `--fit-from` steps on (from 32 000 on, at least half of every version's steps
were trained with the σ = 8 px shift), and where that line reaches each target of
issue #4 — an extrapolation of a trend, not a measurement: it says how far off the targets
are in training, at the speed the newest run measured (its loss log's seconds per step).
"""
import argparse
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = "models/pose_rot6d"
# figure in the eval JSON -> issue #4's target for it (degrees)
FIGURES = {
    "@0 px": (("orientation", "rot6d", "shift_0", "mean_deg"), 12.0),
    "@12 px": (("orientation", "rot6d", "shift_12", "mean_deg"), 18.0),
    "end to end": (("end_to_end", "rot6d", "mean_deg"), 15.0),
    "beyond 3 m": (("orientation", "rot6d", "beyond_3m_mean_deg"), 18.0),
}


def git(*args):
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True).stdout


def versions():
    """(steps, commit) of every committed version of the rot6d head, oldest first, and each
    version's batch size by its steps."""
    by_steps, batch = {}, {}
    for commit in git("log", "--format=%H", "--", f"{MODEL}.ot").decode().split():
        training = json.loads(git("show", f"{commit}:{MODEL}.json"))["training"]
        # the newest commit of a step count wins (log lists newest first)
        by_steps.setdefault(training["steps"], commit)
        batch.setdefault(training["steps"], training["batch"])
    return sorted(by_steps.items()), batch


def evaluate(binary, out, steps, commit, samples, seed):
    folder = out / f"rot6d_{steps}"
    result = folder / "eval.json"
    if result.exists():  # resumable: a finished row is not run again
        return json.loads(result.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("localization", "pose_quaternion", "pose_keypoint"):
        for ext in ("ot", "json"):
            shutil.copy(ROOT / "models" / f"{name}.{ext}", folder)
    for ext in ("ot", "json"):
        (folder / f"pose_rot6d.{ext}").write_bytes(git("show", f"{commit}:{MODEL}.{ext}"))
    command = [str(binary), "eval", "--models", str(folder), "--json", str(result) + ".part",
               "--samples", str(samples), "--seed", str(seed), "--skip-ablations", "--views", "1"]
    print("running:", " ".join(command), file=sys.stderr, flush=True)
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    Path(str(result) + ".part").rename(result)
    return json.loads(result.read_text())


def figure(report, path):
    for key in path:
        report = report[key]
    return report


def thousands(n):
    """12 345 678, grouped as the docs write numbers."""
    return f"{n:,}".replace(",", " ")


def fit(xs, ys):
    """Least squares y = a + b·x."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return my - b * mx, b


def seconds_per_step(last=2000):
    """The newest run's speed: seconds per step over the last `last` steps of its loss log."""
    rows = [line.split(",") for line in (ROOT / f"{MODEL}.loss.csv").read_text().splitlines()]
    rows = [r for r in rows if r and r[0].isdigit()]
    (s0, t0), (s1, t1) = [(int(r[0]), float(r[3])) for r in (rows[-last - 1], rows[-1])]
    return (t1 - t0) / (s1 - s0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for the models and their eval JSON")
    parser.add_argument("--bin", type=Path, default=ROOT / "target/release/hand_orientation")
    parser.add_argument("--samples", type=int, default=500)
    parser.add_argument("--seed", type=int, default=5_000_000)
    parser.add_argument("--fit-from", type=int, default=32_000, help="first step count the line is fitted through")
    parser.add_argument("--last", type=int, default=0, help="only the newest N versions (0: all)")
    args = parser.parse_args()
    if args.seed < 1_000_000:
        parser.error("--seed must be a held-out seed (≥ 1 000 000; training seeds are < 1000)")

    every, batch = versions()
    chosen = every[-args.last:] if args.last > 0 else every
    rows = [(steps, evaluate(args.bin, args.out, steps, commit, args.samples, args.seed)) for steps, commit in chosen]
    print(f"rot6d head against its training steps (`eval --samples {args.samples} --seed {args.seed} "
          f"--skip-ablations --views 1`, mean degrees, eq. 5.5)\n")
    print("| steps | samples seen | " + " | ".join(FIGURES) + " |")
    print("|---" * (len(FIGURES) + 2) + "|")
    for steps, report in rows:
        cells = [f"{figure(report, path):.1f}" for path, _ in FIGURES.values()]
        print(f"| {thousands(steps)} | {thousands(steps * batch[steps])} | " + " | ".join(cells) + " |")

    fitted = [(steps, report) for steps, report in rows if steps >= args.fit_from]
    if len(fitted) < 3:
        sys.exit(f"fewer than 3 versions from {args.fit_from} steps on: no line fitted")
    newest = fitted[-1][0]
    speed = seconds_per_step()
    print(f"\nLine error = a + b·log2(steps) through the {len(fitted)} versions from {thousands(args.fit_from)} steps on; "
          f"where it reaches each target, at {speed:.2f} s per step (the newest run's last 2000 steps):\n")
    print("| figure | a | b (° per doubling) | largest residual | target | steps there | × the newest | hours |")
    print("|---|---|---|---|---|---|---|---|")
    logs = [math.log2(steps) for steps, _ in fitted]
    for name, (path, target) in FIGURES.items():
        ys = [figure(report, path) for _, report in fitted]
        a, b = fit(logs, ys)
        residual = max(abs(y - (a + b * x)) for x, y in zip(logs, ys))
        if b >= 0:
            reach, times, hours = "not on this trend", "–", "–"
        else:
            at = 2.0 ** ((target - a) / b)
            reach, times, hours = thousands(round(at)), f"{at / newest:.0f}", f"{(at - newest) * speed / 3600:.0f}"
        print(f"| {name} | {a:.1f} | {b:.2f} | {residual:.1f} | {target:.0f}° | {reach} | {times} | {hours} |")


if __name__ == "__main__":
    main()
