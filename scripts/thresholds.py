#!/usr/bin/env python3
"""Derives models/thresholds.json (CI's regression limits) from the evaluation report's JSON.

    python3 scripts/thresholds.py docs/evaluation.json > models/thresholds.json

Limits are a little looser than the report's figures: 15 % (at least 1.5 units) above each
error, 8 points below each percentage, so that CI's 300-sample set (about 3 standard errors of
slack) passes for the same models and fails for a real regression.
"""
import json
import sys


def main(path):
    report = json.load(open(path))
    maxima, minima = {}, {}

    def loose_max(pointer, value):
        maxima[pointer] = round(max(value * 1.15, value + 1.5), 2)

    loc = report["localization"]
    loose_max("/localization/mean_px", loc["mean_px"])
    minima["/localization/within_8px_pct"] = round(loc["within_8px_pct"] - 8.0, 1)
    for head, v in report["orientation"].items():
        for shift in ("shift_0", "shift_12"):
            loose_max(f"/orientation/{head}/{shift}/mean_deg", v[shift]["mean_deg"])
        loose_max(f"/end_to_end/{head}/mean_deg", report["end_to_end"][head]["mean_deg"])
    loose_max("/end_to_end/center_mean_px", report["end_to_end"]["center_mean_px"])
    # test-time views: CI's eval runs its default view counts on the same hands
    for views, v in report.get("end_to_end_views", {}).items():
        loose_max(f"/end_to_end_views/{views}/center_mean_px", v["center_mean_px"])
        loose_max(f"/end_to_end_views/{views}/rot6d/mean_deg", v["rot6d"]["mean_deg"])
    json.dump({"derived_from": path, "max": maxima, "min": minima}, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
