#!/usr/bin/env python3
"""Derives models/thresholds.json (CI's regression limits) from the evaluation report's JSON.

    python3 scripts/thresholds.py docs/evaluation.json > models/thresholds.json

CI evaluates the committed models on 300 hands of another held-out seed. For each guarded mean
the limit is the report's figure plus 4 standard errors of the difference between the two
sets' means, sd * sqrt(1/n_report + 1/n_ci), from the figure's own spread in the report; for a
percentage, the binomial spread. The same models pass with a chance of about 3 in 100 000 per
figure; a real regression of a few standard errors fails (a test damages a model to show it).
"""
import json
import math
import sys

CI_SAMPLES = 300
SIGMAS = 4.0


def limit(value, sd, n):
    return round(value + SIGMAS * sd * math.sqrt(1.0 / n + 1.0 / CI_SAMPLES), 2)


def derive(report):
    maxima, minima = {}, {}
    loc = report["localization"]
    maxima["/localization/mean_px"] = limit(loc["mean_px"], loc["sigma_px"], loc["samples"])
    p = loc["within_8px_pct"] / 100.0
    minima["/localization/within_8px_pct"] = round(100.0 * (p - SIGMAS * math.sqrt(p * (1 - p) * (1.0 / loc["samples"] + 1.0 / CI_SAMPLES))), 1)
    for head, v in report["orientation"].items():
        for shift in ("shift_0", "shift_12"):
            maxima[f"/orientation/{head}/{shift}/mean_deg"] = limit(v[shift]["mean_deg"], v[shift]["sd_deg"], v[shift]["samples"])
        e = report["end_to_end"].get(head)  # the one-view combination is a pose-stage row only
        if e is not None:
            maxima[f"/end_to_end/{head}/mean_deg"] = limit(e["mean_deg"], e["sd_deg"], e["samples"])
    e2e = report["end_to_end"]
    maxima["/end_to_end/center_mean_px"] = limit(e2e["center_mean_px"], e2e["center_sd_px"], e2e["samples"])
    if "dense_voted_center_sd_px" in e2e:  # the published centre where the dense head runs
        maxima["/end_to_end/dense_voted_center_mean_px"] = limit(e2e["dense_voted_center_mean_px"], e2e["dense_voted_center_sd_px"], e2e["samples"])
    # test-time views: CI's eval runs its default view counts on the same hands
    for views, v in report.get("end_to_end_views", {}).items():
        maxima[f"/end_to_end_views/{views}/center_mean_px"] = limit(v["center_mean_px"], v["center_sd_px"], v["samples"])
        for head, h in v.items():
            if head in ("rot6d", "dense") or "+" in head:  # the published heads and their mean
                maxima[f"/end_to_end_views/{views}/{head}/mean_deg"] = limit(h["mean_deg"], h["sd_deg"], h["samples"])
    return {"max": maxima, "min": minima}


def violations(got, thresholds):
    """The guarded figures of an eval JSON beyond their limits, as text (empty: all pass)."""
    def at(pointer):
        v = got
        for key in pointer.strip("/").split("/"):
            v = v.get(key) if isinstance(v, dict) else None
        return v if isinstance(v, (int, float)) else float("nan")
    out = [f"{p} = {at(p):.2f} > {lim}" for p, lim in thresholds["max"].items() if not at(p) <= lim]
    out += [f"{p} = {at(p):.2f} < {lim}" for p, lim in thresholds["min"].items() if not at(p) >= lim]
    return out


def main(path):
    t = derive(json.load(open(path)))
    json.dump({"derived_from": path, "ci_samples": CI_SAMPLES, "sigmas": SIGMAS, **t}, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
