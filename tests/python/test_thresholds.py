"""CI's accuracy limits (scripts/thresholds.py): no looser than the default's targets where CI's
own set meets them, and a target it misses is listed, not silently turned into a limit."""

import json

from conftest import load_script


def test_the_committed_limits_are_derived_from_the_report_and_ci_set(root):
    t = load_script("thresholds")
    committed = json.loads((root / "models/thresholds.json").read_text())
    report = json.loads((root / "docs/evaluation.json").read_text())
    # the committed limits are what the script derives from the committed report: the CI set's
    # figures only decide which targets cap them, so the same report gives the same limits
    missed = committed["targets_missed_on_ci_set"]
    ci = {}
    for pointer, v in missed.items():
        node = ci
        keys = pointer.strip("/").split("/")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = v["ci_set"]
    derived = t.derive(report, ci)
    assert derived["max"] == committed["max"] and derived["min"] == committed["min"]
    for pointer, target in t.TARGET_MAX.items():
        if pointer not in missed:
            assert committed["max"][pointer] <= target, pointer


def test_a_target_caps_its_limit_only_where_the_ci_set_meets_it(root):
    t = load_script("thresholds")
    report = json.loads((root / "docs/evaluation.json").read_text())
    pointer = "/end_to_end/dense/mean_deg"
    loose = dict(report, end_to_end=dict(report["end_to_end"], dense=dict(report["end_to_end"]["dense"], mean_deg=14.9, sd_deg=40.0)))
    met = t.derive(loose, {"end_to_end": {"dense": {"mean_deg": 14.0}}})
    assert met["max"][pointer] == 15.0 and pointer not in met["targets_missed_on_ci_set"]
    missed = t.derive(loose, {"end_to_end": {"dense": {"mean_deg": 15.5}}})
    assert missed["max"][pointer] > 15.0
    assert missed["targets_missed_on_ci_set"][pointer] == {"target_at_most": 15.0, "ci_set": 15.5}


def test_the_detector_limits_are_derived_from_its_report_and_lie_below_it(root):
    t = load_script("thresholds")
    committed = json.loads((root / "models/thresholds.json").read_text())["detector"]
    report = json.loads((root / "docs/detector_evaluation.json").read_text())
    derived = t.derive_detector(report, {"target_range": {"hands": committed["ci_hands"]}})
    assert derived["min"] == committed["min"] and committed["ci_frames"] == t.CI_DETECTOR_FRAMES
    for rate in t.DETECTOR_RATES:
        limit = committed["min"][f"/target_range/{rate}"]
        assert 0.0 < limit < report["target_range"][rate], rate
