#!/usr/bin/env python3
"""Checks that the README, the docs and the model card quote the figures of the runs they cite.

    python3 scripts/check_figures.py          # prints what disagrees; exit status 1 if anything

The figures come from the committed outputs of the commands the docs name: the report
(docs/evaluation.json, `hand_orientation eval ... --seed 1000000`), the camera table
(docs/evaluation_sensors.json), the real frames (docs/real_frames.json) and the benchmark
(docs/bench_avx2.json, `hand_orientation bench --repeat 5`). Each check is a phrase, formatted
from those figures, that must appear in a file (whitespace, line breaks and quote markers do
not matter). A doc that quotes an old figure, or a regenerated report the docs were not updated
for, fails.
"""
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


# the names the README gives the non-stereo profiles
NAMES = {"kinect": "Kinect v1", "astra": "Astra", "azure_nfov": "Azure Kinect NFOV",
         "azure_wfov": "Azure Kinect WFOV", "kinect_v2": "Kinect v2", "sr305": "SR305"}


def figures(root=ROOT):
    """The figures the docs quote, by name, from the committed run outputs."""
    ev = json.loads((root / "docs/evaluation.json").read_text())
    bench = json.loads((root / "docs/bench_avx2.json").read_text())
    real = json.loads((root / "docs/real_frames.json").read_text())
    det = json.loads((root / "docs/detector_evaluation.json").read_text())
    cells = json.loads((root / "docs/evaluation_sensors.json").read_text())["rows"]
    o, e = ev["orientation"], ev["end_to_end"]
    f = {
        "loc_px": ev["localization"]["mean_px"],
        "loc_8px": ev["localization"]["within_8px_pct"],
        "center_px": e["dense_voted_center_mean_px"],
        "center_8px": e["dense_voted_center_within_8px_pct"],
        "joints_mm": e["dense"]["joint_error_mean_mm"],
        "views2": ev["end_to_end_views"]["2"]["dense"]["mean_deg"],
        "views2_center_px": ev["end_to_end_views"]["2"]["dense_voted_center_mean_px"],
        "p50_4": bench["latency_ms"]["p50"],
        "fps_2": bench["fps_2_hands"],
        "python_ratio": bench["python_reference_ratio"],
        "python_opt_ratio": bench["python_optimized_ratio"],
        "floor_ratio": bench["compute_floor_ratio"],
        "sgemm": bench["sgemm_gflops"],
        "real_behind_mm": real["real"]["surface_median_mm"]["mean"],
        "synth_behind_mm": real["synthetic"]["surface_median_mm"]["mean"],
        "real_turn": real["real"]["turn_deg"]["mean"],
        "synth_turn": real["synthetic"]["turn_deg"]["mean"],
        "real_centre_px": real["real"]["centre_px"]["mean"],
        "real_orientation": real["real"]["orientation_deg"]["mean"],
        "real_label_unc": real["real"]["label_uncertainty_deg"]["mean"],
        "det_recall": 100 * det["target_range"]["recall"],
        "det_stream_recall": 100 * det["streams"]["counts"]["recall"],
        "det_stream_precision": 100 * det["streams"]["counts"]["precision"],
        "det_stream_side": 100 * det["streams"]["counts"]["side_accuracy"],
        "det_stream_hands": f'{det["streams"]["counts"]["hands"]:,}'.replace(",", " "),
        "det_precision": 100 * det["target_range"]["precision"],
        "det_side": 100 * det["target_range"]["side_accuracy"],
        "det_moved_recall": 100 * det["moved"]["recall"],
        "det_own_across": 100 * det["detections_position"]["across_median_m"],
        "det_own_along": 100 * det["detections_position"]["along_median_m"],
        "det_own_within": 100 * det["detections_position"]["across_within_4cm"],
        "det_moved_across": 100 * det["moved_position"]["across_median_m"],
        "det_moved_within": 100 * det["moved_position"]["across_within_4cm"],
        "det_pub_across": 100 * det["position"]["across_median_m"],
        "det_pub_along": 100 * det["position"]["along_median_m"],
        "det_moved_precision": 100 * det["moved"]["precision"],
        "det_own_recall": 100 * det["detections"]["recall"],
        "det_own_precision": 100 * det["detections"]["precision"],
        "det_near": 100 * det["orientation"]["near_recall"],
        "det_centre": 100 * det["orientation"]["centre_within_4cm"],
        "det_e2e": det["orientation"]["from_detections_mean_deg"],
        "det_e2e_tracker": det["orientation"]["from_tracker_mean_deg"],
        "real_det_found": real["detector"]["hand_found_within_4cm"],
        "real_det_right": real["detector"]["side_right"],
        "real_det_elsewhere": real["detector"]["detections_elsewhere"],
    }
    cell = {(r["sensor"], r["bin"]): r["mean_deg"] for r in cells}
    stereo, other = ("d415", "d435", "d455"), ("kinect", "astra", "azure_nfov", "azure_wfov", "kinect_v2", "sr305")
    for s in stereo:
        f[f"{s}_mid"] = cell[(s, "0.8-3.5")]
    near = [cell[(s, "0.8-3.5")] for s in stereo]
    far = [cell[(s, "beyond 2.5")] for s in stereo]
    rest = [cell[(s, "0.8-3.5")] for s in other]
    f.update(stereo_mid_lo=min(near), stereo_mid_hi=max(near), stereo_far_lo=min(far), stereo_far_hi=max(far))
    f.update(other_mid_lo=min(rest), other_mid_hi=max(rest))
    f["within_15"] = " and ".join(sorted(NAMES[s] for s in other if cell[(s, "0.8-3.5")] <= 15.0))
    for s in stereo:
        f[f"{s}_variant_row"] = " | ".join(f"{cell[(s, b)]:.1f}°" for b in ("0.3-0.8", "0.8-3.5", "3.5-4.5", "beyond 2.5"))
    for name, head in (("dense", "dense"), ("blend", "dense:16+rot6d"), ("blend1", "dense:16+rot6d, one view"), ("rot6d", "rot6d"), ("quaternion", "quaternion"), ("keypoint", "keypoint")):
        f[f"{name}_0"] = o[head]["shift_0"]["mean_deg"]
        f[f"{name}_12"] = o[head]["shift_12"]["mean_deg"]
        f[f"{name}_3m"] = o[head]["beyond_3m_mean_deg"]
        f[f"{name}_e2e"] = e[head]["mean_deg"]
        f[f"{name}_e2e_median"] = e[head]["median_deg"]
    # the calibrated confidence on the camera table's hands
    conf = json.loads((root / "docs/evaluation_sensors.json").read_text())["confidence"]
    keep = {round(k["threshold"], 1): k for k in conf["coverage"]}
    f.update({
        "conf_auc_votes": conf["auc_votes"], "conf_auc_margin": conf["auc_margin"],
        "conf_auc": conf["auc_calibrated"], "conf_gap": conf["largest_gap_pts"],
        "conf_beyond": conf["beyond_45_pct"],
        "keep_05": keep[0.5]["kept_pct"], "beyond_05": keep[0.5]["beyond_45_pct"],
        "keep_09": keep[0.9]["kept_pct"], "beyond_09": keep[0.9]["beyond_45_pct"],
    })
    return f


# (file, phrase): the phrase formatted with figures() must appear in the file
PHRASES = [
    ("docs/method.md", "as well as the vote\nconfidence does (AUC {conf_auc_margin:.2f} and {conf_auc_votes:.2f}), and the two together better ({conf_auc:.2f})"),
    ("docs/method.md", "its bins are within {conf_gap:.1f} points of the share they\nclaim, and keeping the hands with a confidence of at least 0.5 keeps {keep_05:.0f} % of them with {beyond_05:.1f} %\nbeyond 45° ({conf_beyond:.1f} % of all), at least 0.9 keeps {keep_09:.0f} % with {beyond_09:.1f} %"),
    ("docs/ros.md", "0.5 keeps {keep_05:.0f} % of the hands and takes the share beyond 45° from {conf_beyond:.1f} % to {beyond_05:.1f} %, 0.9 keeps {keep_09:.0f} % with {beyond_09:.1f} % beyond 45°"),
    ("README.md", "{dense_e2e:.1f}° end to end on held-out synthetic Kinect scenes"),
    ("README.md", "published centre {center_px:.2f} px, {center_8px:.1f} % ≤ 8 px [4.2 px, 92.2 %] | {dense_0:.1f}° | {dense_12:.1f}° | {dense_e2e:.1f}° ({dense_e2e_median:.1f}°) | {dense_3m:.1f}° |"),
    ("README.md", "| {blend_0:.1f}° | {blend_12:.1f}° | {blend_e2e:.1f}° ({blend_e2e_median:.1f}°) | {blend_3m:.1f}° |"),
    ("README.md", "localization net {loc_px:.1f} px, {loc_8px:.1f} % ≤ 8 px | {rot6d_0:.1f}° | {rot6d_12:.1f}° | {rot6d_e2e:.1f}° ({rot6d_e2e_median:.1f}°) | {rot6d_3m:.1f}° |"),
    ("README.md", "| {views2:.1f}° |"),
    ("README.md", "(`second_view_above=None`) | | {blend1_0:.1f}° | {blend1_12:.1f}° | {blend1_e2e:.1f}° ({blend1_e2e_median:.1f}°) | {blend1_3m:.1f}° |"),
    ("README.md", "| quaternion | | {quaternion_0:.1f}° [18.7°] | {quaternion_12:.1f}° [28.1°] | {quaternion_e2e:.1f}° | {quaternion_3m:.1f}° |"),
    ("README.md", "| keypoint | | {keypoint_0:.1f}° [19.0°] | {keypoint_12:.1f}° [31.6°] | {keypoint_e2e:.1f}° | {keypoint_3m:.1f}° |"),
    ("models/README.md", "| D415 | stereo variant | {d415_variant_row} |"),
    ("models/README.md", "| D435 | stereo variant | {d435_variant_row} |"),
    ("models/README.md", "| D455 | stereo variant | {d455_variant_row} |"),
    ("README.md", "the published centre {center_px:.1f} px, {center_8px:.1f} % within 8 px; {dense_0:.1f}° at 0 px, {dense_12:.1f}° at 12 px, {dense_e2e:.1f}° end to end (median {dense_e2e_median:.1f}°), {dense_3m:.1f}° beyond 3 m"),
    ("README.md", "({blend_e2e:.1f}° against {dense_e2e:.1f}°)"),
    ("README.md", "sgemm {sgemm:.0f} GFLOP/s in that run"),
    ("README.md", "{p50_4:.2f} ms p50 for four hands"),
    ("README.md", "{fps_2:.0f} FPS for two hands"),
    ("README.md", "{python_ratio:.1f}× faster than the same pipeline written with numpy + PyTorch"),
    ("README.md", "({python_opt_ratio:.1f}× against that reference"),
    ("README.md", "{floor_ratio:.2f}× the compute floor"),
    ("models/README.md", "{loc_px:.1f} px mean, {loc_8px:.1f} % ≤ 8 px"),
    ("models/README.md", "{dense_0:.1f}° @0 px, {dense_12:.1f}° @12 px, **{dense_e2e:.1f}° end to end (median {dense_e2e_median:.1f}°)**, {dense_3m:.1f}° beyond 3 m; published centre {center_px:.2f} px, {center_8px:.1f} % ≤ 8 px; joints {joints_mm:.1f} mm"),
    ("models/README.md", "{rot6d_0:.1f}° @0 px, {rot6d_12:.1f}° @12 px, {rot6d_e2e:.1f}° end to end"),
    ("models/README.md", "{quaternion_0:.1f}° @0 px, {quaternion_12:.1f}° @12 px, {quaternion_e2e:.1f}° end to end"),
    ("models/README.md", "{keypoint_0:.1f}° @0 px, {keypoint_12:.1f}° @12 px, {keypoint_e2e:.1f}° end to end"),
    ("models/README.md", "{blend_0:.1f}° @0 px, {blend_12:.1f}° @12 px, {blend_e2e:.1f}° end to end"),
    ("models/README.md", "the default gives {views2:.1f}° end to end"),
    ("models/README.md", "joints {real_behind_mm:.1f} mm behind the observed surface against {synth_behind_mm:.1f} mm"),
    ("models/README.md", "turns the estimate within {real_turn:.1f}° against {synth_turn:.1f}°"),
    ("models/README.md", "the published centre lies {real_centre_px:.1f} px from them"),
    ("models/README.md", "rotation lies {real_orientation:.1f}° from the hand frame they make, where the labels are themselves good to about {real_label_unc:.1f}°"),
    ("README.md", "the default lies {real_orientation:.1f}° from the labels' hand frame (the labels themselves are good to about {real_label_unc:.1f}°)"),
    ("models/README.md", "recall {det_recall:.1f} %, precision {det_precision:.1f} % within 4 cm at 0.3–3.5 m, side {det_side:.1f} %"),
    ("docs/detector.md", "| recall (a published hand within 4 cm) | {det_recall:.1f} % |"),
    ("docs/detector.md", "it lies a median {det_own_across:.1f} cm beside\nthe hand across the ray ({det_own_along:.1f} cm along it), {det_own_within:.1f} % of those within 4 cm across"),
    ("docs/detector.md", "the hand ({det_moved_across:.1f} cm across the ray, {det_moved_within:.1f} % within 4 cm;"),
    ("docs/detector.md", "pose stage puts it, {det_pub_across:.1f} cm across the ray and {det_pub_along:.1f} cm along it"),
    ("docs/detector.md", "| precision | {det_precision:.1f} % |"),
    ("docs/detector.md", "recall {det_stream_recall:.1f} %, precision {det_stream_precision:.1f} % and side\n{det_stream_side:.1f} % on {det_stream_hands} hands"),
    ("README.md", "finds {det_stream_recall:.1f} % of the hands, {det_stream_precision:.1f} % of what it publishes is a hand, and the tracks' sides are\nright for {det_stream_side:.1f} %"),
    ("docs/detector.md", "| side right | {det_side:.1f} % |"),
    ("docs/detector.md", "before the localization stage | {det_own_recall:.1f} %, {det_own_precision:.1f} % |"),
    ("docs/detector.md", "| a published hand within 10 cm | {det_near:.1f} % |"),
    ("docs/detector.md", "| recall and precision of the moved detections, before the pose stage | {det_moved_recall:.1f} %, {det_moved_precision:.1f} % |"),
    ("docs/detector.md", "| published centre within 4 cm, on those hands | {det_centre:.1f} % |"),
    ("docs/detector.md", "| {det_e2e:.1f}° / {det_e2e_tracker:.1f}° |"),
    ("docs/detector.md", "within 4 cm of the hand in {real_det_found} of them, named the right hand in {real_det_right} of those"),
    ("docs/detector.md", "and {real_det_elsewhere} published hands lie elsewhere"),
    ("README.md", "it finds {det_recall:.1f} % of the hands within 4 cm"),
    ("README.md", "names {det_side:.1f} % of them with the right side"),
    ("README.md", "and finds {real_det_found} of the 19 real SR305 hands"),
    ("README.md", "default meets 15° at 0.8–3.5 m for the {within_15} only, and errs {d435_mid:.0f}° (D435), {d455_mid:.0f}° (D455) and {d415_mid:.0f}° (D415) there and {stereo_far_lo:.0f}–{stereo_far_hi:.0f}° beyond 2.5 m on the stereo cameras"),
    ("models/README.md", "the default errs {stereo_mid_lo:.0f}–{stereo_mid_hi:.0f}° at 0.8–3.5 m and {stereo_far_lo:.0f}–{stereo_far_hi:.0f}° beyond 2.5 m"),
    ("models/README.md", "structured-light cameras are within {other_mid_lo:.1f}–{other_mid_hi:.1f}°"),
    ("docs/ros.md", "a frame of four hands takes ≈ {p50_4:.1f} ms"),
    ("docs/ros.md", "is {blend_e2e:.1f}° end to end against the default's {dense_e2e:.1f}° on the report seed"),
    ("docs/ros.md", "end to end {dense_e2e:.1f}° → {views2:.1f}° at 2 views, the published centre {center_px:.2f} → {views2_center_px:.2f} px"),
]


def flat(text):
    """Whitespace, line breaks and the markers of quoted lines collapsed to single spaces."""
    return re.sub(r"\s+", " ", re.sub(r"\n[ \t]*>[ \t]?", "\n", text))


def disagreements(root=ROOT, values=None):
    """The phrases missing from their files, as text (empty: the docs agree with the runs)."""
    values = figures(root) if values is None else values
    out = []
    for name, phrase in PHRASES:
        want = phrase.format(**values)
        if flat(want) not in flat((root / name).read_text()):
            out.append(f"{name}: no {want!r}")
    return out


def main():
    missing = disagreements()
    for m in missing:
        print(m)
    if missing:
        sys.exit(1)
    print(f"{len(PHRASES)} figures agree")


if __name__ == "__main__":
    main()
