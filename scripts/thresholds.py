#!/usr/bin/env python3
"""Derives models/thresholds.json (CI's regression limits) from the evaluation report's JSON.

    hand_orientation eval --samples 300 --seed 2000000 --skip-ablations --json /tmp/ci.json
    hand_orientation eval-detector --frames 150 --seed 2000000 --skip-orientation --json /tmp/ci_detector.json
    python3 scripts/thresholds.py docs/evaluation.json /tmp/ci.json \
        docs/detector_evaluation.json /tmp/ci_detector.json > models/thresholds.json

CI evaluates the committed models on 300 hands of another held-out seed (the check is the test
`the_committed_models_stay_under_their_thresholds` in cli/tests/cli.rs). For each guarded mean
the limit is the report's figure plus 4 standard errors of the difference between the two
sets' means, sd * sqrt(1/n_report + 1/n_ci), from the figure's own spread in the report; for a
median the same with the report's standard error of that median (distribution-free, from its
order statistics) scaled to each set's size; for a percentage, the binomial spread (with at least one
hand in the report's count, so that a rate of 0 still allows a hand or two). The same models
pass with a chance of about 3 in 100 000 per figure; a real regression of a few standard errors
fails (a test damages the published head to show it).

The hand detector's recall, precision and side accuracy of its published hands at 0.3-3.5 m
(the third argument, `eval-detector`'s report; the fourth, CI's run of it on 150 frames of the
same seed, the test `the_committed_detector_stays_above_its_thresholds`) get lower limits the
same way, from the binomial spread with the report's and CI's hand counts; none of them meets
its target, so they are regression limits alone.

Where the product states a target for a figure of the default (README, docs/evaluation.md), the
limit is never looser than the target: the report's figure plus its spread, or the target,
whichever is tighter — where the models meet the target on CI's own set (the second argument,
CI's evaluation of the models). A target they miss there cannot be a limit the same models
pass; it is listed under "targets_missed_on_ci_set" with both figures, and its limit is the
regression limit alone.
"""
import json
import math
import sys

CI_SAMPLES = 300
CI_DETECTOR_FRAMES = 150
SIGMAS = 4.0
DETECTOR_RATES = ("recall", "precision", "side_accuracy")

# The published default's targets (README "Accuracy", docs/evaluation.md "Where the targets stand").
DEFAULT = "dense"
TARGET_MAX = {
    f"/orientation/{DEFAULT}/shift_0/mean_deg": 12.0,
    f"/orientation/{DEFAULT}/shift_12/mean_deg": 18.0,
    f"/end_to_end/{DEFAULT}/mean_deg": 15.0,
    f"/orientation/{DEFAULT}/beyond_3m_mean_deg": 18.0,
    "/end_to_end/dense_voted_center_mean_px": 3.0,
}
TARGET_MIN = {"/end_to_end/dense_voted_center_within_8px_pct": 95.0}


def spread(sd, n):
    return SIGMAS * sd * math.sqrt(1.0 / n + 1.0 / CI_SAMPLES)


def rate_spread(pct, n, n_ci=CI_SAMPLES):
    p = max(pct / 100.0, 1.0 / n)
    return 100.0 * SIGMAS * math.sqrt(p * (1 - p) * (1.0 / n + 1.0 / n_ci))


def at(report, pointer):
    v = report
    for key in pointer.strip("/").split("/"):
        v = v.get(key) if isinstance(v, dict) else None
    return v


def derive(report, ci=None):
    """The limits from the report; with CI's own evaluation `ci`, the targets it misses."""
    maxima, minima, missed = {}, {}, {}

    def target_max(pointer):
        t = TARGET_MAX.get(pointer, math.inf)
        got = at(ci, pointer) if ci is not None else None
        if got is not None and got > t:
            missed[pointer] = {"target_at_most": t, "ci_set": round(got, 2)}
            return math.inf
        return t

    def target_min(pointer):
        t = TARGET_MIN.get(pointer, -math.inf)
        got = at(ci, pointer) if ci is not None else None
        if got is not None and got < t:
            missed[pointer] = {"target_at_least": t, "ci_set": round(got, 2)}
            return -math.inf
        return t

    def at_most(pointer, value, sd, n):
        maxima[pointer] = round(min(value + spread(sd, n), target_max(pointer)), 2)

    def median_at_most(pointer, value, se, n):
        at_most(pointer, value, se * math.sqrt(n), n)  # se * sqrt(n): the sd-equivalent spread

    def pct_at_most(pointer, pct, n):
        maxima[pointer] = round(pct + rate_spread(pct, n), 1)

    def pct_at_least(pointer, pct, n):
        minima[pointer] = round(max(pct - rate_spread(pct, n), target_min(pointer)), 1)

    loc = report["localization"]
    at_most("/localization/mean_px", loc["mean_px"], loc["sigma_px"], loc["samples"])
    pct_at_least("/localization/within_8px_pct", loc["within_8px_pct"], loc["samples"])
    for head, v in report["orientation"].items():
        for shift in ("shift_0", "shift_12"):
            s = v[shift]
            at_most(f"/orientation/{head}/{shift}/mean_deg", s["mean_deg"], s["sd_deg"], s["samples"])
            if head == DEFAULT:
                median_at_most(f"/orientation/{head}/{shift}/median_deg", s["median_deg"], s["median_se_deg"], s["samples"])
        b = v.get("beyond_3m_samples")
        if head == DEFAULT and b:
            at_most(f"/orientation/{head}/beyond_3m_mean_deg", v["beyond_3m_mean_deg"], v["beyond_3m_sd_deg"], b)
        if head == DEFAULT:
            pct_at_most(f"/orientation/{head}/tail_shift_0/over_45_pct", v["tail_shift_0"]["over_45_pct"], v["shift_0"]["samples"])
        e = report["end_to_end"].get(head)  # the one-view combination is a pose-stage row only
        if e is not None:
            at_most(f"/end_to_end/{head}/mean_deg", e["mean_deg"], e["sd_deg"], e["samples"])
            if head == DEFAULT:
                median_at_most(f"/end_to_end/{head}/median_deg", e["median_deg"], e["median_se_deg"], e["samples"])
            if "joint_error_sd_mm" in e:  # the heads with joints
                at_most(f"/end_to_end/{head}/joint_error_mean_mm", e["joint_error_mean_mm"], e["joint_error_sd_mm"], e["samples"])
                median_at_most(f"/end_to_end/{head}/joint_error_median_mm", e["joint_error_median_mm"], e["joint_error_median_se_mm"], e["samples"])
    e2e = report["end_to_end"]
    n = e2e["samples"]
    pct_at_most("/end_to_end/failed_pct", e2e["failed_pct"], n)
    at_most("/end_to_end/center_mean_px", e2e["center_mean_px"], e2e["center_sd_px"], n)
    if "dense_voted_center_sd_px" in e2e:  # the published centre where the dense head runs
        at_most("/end_to_end/dense_voted_center_mean_px", e2e["dense_voted_center_mean_px"], e2e["dense_voted_center_sd_px"], n)
        pct_at_least("/end_to_end/dense_voted_center_within_8px_pct", e2e["dense_voted_center_within_8px_pct"], n)
    # test-time views: CI's eval runs its default view counts on the same hands
    for views, v in report.get("end_to_end_views", {}).items():
        at_most(f"/end_to_end_views/{views}/center_mean_px", v["center_mean_px"], v["center_sd_px"], v["samples"])
        for head, h in v.items():
            if head in ("rot6d", "dense") or "+" in head:  # the published heads and their mean
                at_most(f"/end_to_end_views/{views}/{head}/mean_deg", h["mean_deg"], h["sd_deg"], h["samples"])
    missing = [p for p in list(TARGET_MAX) + list(TARGET_MIN) if p not in maxima and p not in minima]
    if missing:
        raise SystemExit(f"the report lacks the figures of targets {missing}: regenerate it with this build's eval")
    return {"max": maxima, "min": minima, "targets_missed_on_ci_set": missed}


def derive_detector(report, ci):
    """Lower limits (fractions) of the published hands' rates at 0.3-3.5 m."""
    r, n_ci = report["target_range"], ci["target_range"]["hands"]
    minima = {
        f"/target_range/{rate}": round(r[rate] - rate_spread(100.0 * r[rate], r["hands"], n_ci) / 100.0, 3)
        for rate in DETECTOR_RATES
    }
    return {"ci_frames": CI_DETECTOR_FRAMES, "ci_hands": n_ci, "min": minima}


def main(path, ci_path=None, detector_path=None, detector_ci_path=None):
    ci = json.load(open(ci_path)) if ci_path else None
    t = derive(json.load(open(path)), ci)
    source = path if ci is None else (
        f"{path}, with the CI set of `hand_orientation eval --samples {CI_SAMPLES} --seed 2000000 --skip-ablations`")
    out = {"derived_from": source, "ci_samples": CI_SAMPLES, "sigmas": SIGMAS, **t}
    if detector_path:
        out["detector"] = {
            "derived_from": f"{detector_path}, with the CI set of `hand_orientation eval-detector --frames {CI_DETECTOR_FRAMES} --seed 2000000 --skip-orientation`",
            **derive_detector(json.load(open(detector_path)), json.load(open(detector_ci_path))),
        }
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3, 5):
        raise SystemExit(__doc__)
    main(*sys.argv[1:5])
