#!/usr/bin/env python3
"""Seeded random arguments through the Python API: `Estimator.estimate` with depth arrays of
every dtype, 0-d to 4-d, strided, reversed, read-only, Fortran-ordered and huge (zero-stride
views of one element), cameras of wild numbers and wrong kinds, and hand guesses anywhere, of
wrong kinds, and too many. A case passes when it answers or raises one of the module's errors
(`hand_orientation.Error` and its subclasses) within the time limit; anything else — another
exception, a crash, a case over the limit — fails the run.

    .venv/bin/python scripts/fuzz_python.py --cases 100000 --json docs/fuzz_python.json
"""

import argparse
import collections
import json
import sys
import time
import warnings

import numpy as np

import hand_orientation as ho

DTYPES = [np.uint8, np.int8, np.uint16, np.int16, np.uint32, np.int32, np.uint64, np.int64, np.float16,
          np.float32, np.float64, np.bool_, np.complex64, object, "U3", "datetime64[s]"]
EDGES = [np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-300, -1.0, 1e300, np.finfo(np.float64).max, 5e-324, 1e7]


def wild(rng, plausible):
    if rng.random() < 0.4:
        return float(rng.choice(EDGES))
    return float((rng.random() * 2 - 1) * plausible * (1e3 if rng.random() < 0.2 else 1.0))


def depth_case(rng, good):
    kind = rng.integers(8)
    if kind == 0:  # the good frame, as it is
        return good
    if kind == 1:  # another dtype, same size
        dtype = DTYPES[rng.integers(len(DTYPES))]
        try:
            return good.astype(dtype)
        except (TypeError, ValueError):
            return np.zeros(good.shape, dtype=dtype)
    if kind == 2:  # another number of dimensions
        ndim = int(rng.integers(5))
        shape = tuple(int(rng.integers(1, 8)) for _ in range(ndim))
        return np.zeros(shape, dtype=np.float32 if rng.random() < 0.5 else np.uint16)
    if kind == 3:  # strided, reversed or transposed views of the good frame
        return [good[::2, ::2], good[::-1], good.T, good[:, ::-1], good[1:, :-1]][int(rng.integers(5))]
    if kind == 4:  # read-only or Fortran-ordered
        a = np.asfortranarray(good) if rng.random() < 0.5 else good.copy()
        a.setflags(write=False)
        return a
    if kind == 5:  # huge shapes that take no memory: one element seen everywhere
        one = np.zeros(1, dtype=np.float32 if rng.random() < 0.5 else np.uint16)
        h, w = int(rng.choice([480, 10**5, 2**31 - 1])), int(rng.choice([640, 10**5]))
        return np.lib.stride_tricks.as_strided(one, shape=(h, w), strides=(0, 0), writeable=False)
    if kind == 6:  # wild values in the right layout
        a = good.copy()
        n = int(rng.integers(1, 5000))
        idx = (rng.integers(a.shape[0], size=n), rng.integers(a.shape[1], size=n))
        a[idx] = [wild(rng, 3.0) for _ in range(n)] if a.dtype == np.float32 else rng.integers(0, 65536, size=n)
        return a
    return [None, 3, "depth", [[1.0, 2.0]], np.float32(1.0)][int(rng.integers(5))]


def camera_case(rng, good):
    kind = rng.integers(5)
    fx, fy, cx, cy, w, h = good.fx, good.fy, good.cx, good.cy, good.width, good.height
    if kind == 0:
        return ho.Camera(fx, fy, cx, cy, w, h)
    if kind == 1:
        values = [fx, fy, cx, cy]
        values[int(rng.integers(4))] = wild(rng, 600.0)
        return ho.Camera(*values, w, h)
    if kind == 2:
        return {"fx": wild(rng, 600), "fy": fy, "cx": cx, "cy": cy, "width": w, "height": h}
    if kind == 3:
        return ho.Camera(fx, fy, cx, cy, int(rng.choice([0, 1, w, 2**31, 10**9])), h)
    return [None, "xtion", (1, 2, 3), {"fx": 1}, 7][int(rng.integers(5))]


def hands_case(rng, near):
    kind = rng.integers(6)
    side = ["left", "right", "up", "", None][int(rng.integers(5))] if rng.random() < 0.2 else ("left" if rng.random() < 0.5 else "right")
    if kind == 0:
        return [ho.Hand("left" if rng.random() < 0.5 else "right", tuple(near))]
    if kind == 1:
        return [(side, (wild(rng, 1), wild(rng, 1), wild(rng, 3)))]
    if kind == 2:
        return [{"side": side, "position": [near[0], near[1], -near[2]]}]
    if kind == 3:  # more than one frame's worth
        return [ho.Hand("left", tuple(near))] * int(rng.choice([65, 200, 4097]))
    if kind == 4:  # endless
        return iter(lambda: ho.Hand("left", tuple(near)), None)
    return [None, 3, "hands", [("left",)], [{"side": "left"}]][int(rng.integers(5))]


WILD_COUNTS = [-1, 0, 1, 2, 8, 33, 10**6, 2**40, 2**64, 1.5, "2", None, True]
WILD_TEXT = [None, "dense", "dense:16+rot6d", "euler", "", "\ud800", "x" * 100_000, 7]


def parameters_case(rng):
    """An Estimator with resource parameters in and beyond their bounds (threads, views, head,
    heads, second_view_above): built, or refused with the module's error."""
    pick = lambda values: values[int(rng.integers(len(values)))]  # noqa: E731
    return dict(threads=pick(WILD_COUNTS), views=pick(WILD_COUNTS), head=pick(WILD_TEXT),
                extra_heads=pick([None, "none", "all", "\ud800", "rot6d,rot6d"]),
                second_view_above=pick([None, 30.0, -1.0, 1e300, float("nan"), "x"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--case-limit-ms", type=float, default=2000.0)
    ap.add_argument("--json")
    args = ap.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)  # the casts to wild values are the point
    rng = np.random.default_rng(args.seed)
    est = ho.Estimator(extra_heads="rot6d,dense")
    good, labels = ho.render_scene(seed=5)
    near = np.asarray(labels["tracker_guess"])
    outcomes = collections.Counter()
    failures, slowest = 0, 0.0
    started = time.perf_counter()
    for case in range(args.cases):
        depth, camera, hands = depth_case(rng, good), camera_case(rng, labels["camera"]), hands_case(rng, near)
        params = parameters_case(rng) if case % 20 == 19 else None
        t = time.perf_counter()
        try:
            if params is not None:
                ho.Estimator(**params)
                outcome = "answered: parameters accepted"
                raise StopIteration
            results = est.estimate(depth, camera, hands)
            ok = sum(r.ok for r in results)
            outcome = "answered: " + ("every hand" if ok == len(results) else "some hands" if ok else "no hand") + " estimated"
            for r in results:
                if r.ok and not np.all(np.isfinite(r.rotation)):
                    outcome = "NON-FINITE rotation"
        except StopIteration:
            pass
        except ho.Error as e:
            outcome = type(e).__name__
        except Exception as e:  # noqa: BLE001 - anything but the module's errors is a finding
            outcome = f"UNEXPECTED {type(e).__name__}: {e}"
        ms = (time.perf_counter() - t) * 1e3
        slowest = max(slowest, ms)
        if outcome.startswith(("UNEXPECTED", "NON-FINITE")) or ms > args.case_limit_ms:
            failures += 1
            print(f"case {case}: {outcome} in {ms:.0f} ms", file=sys.stderr)
        outcomes[outcome.split(":")[0] if outcome.startswith(("UNEXPECTED",)) else outcome] += 1
    report = {"command": " ".join(sys.argv), "seed": args.seed, "cases": args.cases, "failures": failures,
              "slowest_ms": slowest, "wall_s": time.perf_counter() - started, "outcomes": dict(sorted(outcomes.items()))}
    print(json.dumps(report, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            f.write(json.dumps(report, indent=1) + "\n")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
