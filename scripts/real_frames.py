#!/usr/bin/env python3
"""Label-free figures of the estimator on real depth frames, beside the same figures on
synthetic frames of the same sensor profile, and the gallery of the real frames.

    .venv/bin/python scripts/real_frames.py --json docs/real_frames.json \
        --report docs/real_frames.md --gallery docs/real_frames.png

The real frames are data/real_sr305/ (19 RealSense SR305 frames of a person holding the right
hand out at 0.45-0.65 m; MIT, data/real_sr305/README.md). They have no labels, so three checks
that need none are made on every hand, real and synthetic alike:

* surface: the dense head's voted joints, projected into the image, lie on or just behind
  the observed surface: joint depth minus the depth measured at its pixel (joints are inside
  the hand, so a few mm to 2 cm behind its skin is right); reported as the median over joints
  and the share within -10 mm .. +30 mm;
* mirror: the frame flipped left-right with the side swapped (a left hand's mirror image is a
  right hand) must give the mirrored estimate, S R S with S = diag(-1, 1, 1): the angle between
  the two, in degrees. The pipeline mirrors right hands into left ones before its networks, so
  this one is exact by construction (0 up to rounding): it checks the mirroring, not the
  networks, and is no domain-gap figure;
* turn: the frame turned by 90, 180 and 270 degrees (exactly, as a camera rolled about its
  optical axis) must give the estimate turned by the same angle: the mean angle, in degrees.

An ideal estimator scores 0 deg on both equivariance checks; the synthetic figure is what the
networks reach on the data they learnt from, and the gap between the synthetic and the real
figure is the domain gap the report tracks.

The real frames' hand centres were placed by eye (data/real_sr305/labels.json: the midpoint of
the middle- and ring-finger roots, good to about 15 px); each hand's guess is that centre, its
depth the median measured within 5 px plus 1 cm (the centre lies inside the hand). A synthetic
hand's guess is its true centre. With the labels, one figure that needs them: the published
centre's distance (px) to the labelled centre.

The real frames' wrists and index- and little-finger roots were placed by eye too
(data/real_sr305/keypoints.json, good to about 8 px and 5 px); read with the frame's depth,
they make a hand frame as the method defines it (the keypoint head's: y from the wrist to the
roots' midpoint, x across to the index root), and the default's rotation is measured against it:

* orientation: the angle between the estimated rotation and the labels' hand frame (deg);
* the labels' own uncertainty: the mean angle the labels' frame turns by when each placed point
  moves by its stated error (normal, that many px per axis; 200 seeded draws per frame). An
  exact estimator would score about this much against such labels.

With --detector, the hand detector runs on the real frames too: whether a detection lies within
10 cm (and 4 cm) of the labelled centre, its side, and the detections elsewhere.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

import hand_orientation as ho
from hand_orientation import viz

ROOT = Path(__file__).resolve().parent.parent
REAL = ROOT / "data" / "real_sr305"
# the dataset's README: focal length 476.007 px, principal point (313.683, 242.755), 1/8 mm
REAL_CAMERA = ho.Camera(476.007, 476.007, 313.683, 242.755, 640, 480)
REAL_UNIT_M = 0.000125
S = np.diag([-1.0, 1.0, 1.0])


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def real_frames() -> list[tuple[str, np.ndarray]]:
    """(name, metres float32 with NaN invalid) of every real frame, in name order."""
    out = []
    for path in sorted(REAL.glob("*.png")):
        raw = ho.read_depth_png(str(path))
        d = raw.astype(np.float32) * REAL_UNIT_M
        d[raw == 0] = np.nan
        out.append((path.stem, d))
    return out


LABELS = REAL / "labels.json"
KEYPOINTS = REAL / "keypoints.json"
KEYPOINT_NAMES = ("wrist", "index_root", "pinkie_root")


def labelled_pixels() -> dict[str, tuple[int, int]]:
    """Each real frame's hand centre placed by eye, (u, v) px, by frame name."""
    return {k: tuple(v) for k, v in json.loads(LABELS.read_text())["centres_px"].items()}


def labelled_centre(depth: np.ndarray, camera: ho.Camera, uv) -> np.ndarray | None:
    """The 3-D point of a labelled centre pixel: the median depth measured within 5 px, plus
    1 cm (the centre lies inside the hand); None where nothing was measured there."""
    u, v = int(uv[0]), int(uv[1])
    window = depth[max(v - 5, 0):v + 6, max(u - 5, 0):u + 6]
    window = window[np.isfinite(window) & (window > 0.1)]
    if window.size == 0:
        return None
    return point_at((u, v), float(np.median(window)) + 0.01, camera)


def labelled_keypoints() -> tuple[dict[str, list], list[float]]:
    """Each real frame's wrist, index and little-finger roots placed by eye, [(u, v)] px in
    KEYPOINT_NAMES order, by frame name; and each point's stated error (px)."""
    data = json.loads(KEYPOINTS.read_text())
    points = {k: [tuple(v[n]) for n in KEYPOINT_NAMES] for k, v in data["keypoints_px"].items()}
    return points, [float(data["uncertainty_px"][n]) for n in KEYPOINT_NAMES]


def keypoint_point(depth: np.ndarray, camera: ho.Camera, uv) -> np.ndarray | None:
    """The 3-D point of a placed keypoint pixel: the median of the readings within 3 px that lie
    within 3 cm of the nearest (a point near the hand's outline sees the background too), plus
    1 cm (the joint lies inside the hand); None where nothing was measured there."""
    u, v = int(round(uv[0])), int(round(uv[1]))
    window = depth[max(v - 3, 0):v + 4, max(u - 3, 0):u + 4]
    window = window[np.isfinite(window) & (window > 0.1)]
    if window.size == 0:
        return None
    return point_at(uv, float(np.median(window[window < window.min() + 0.03])) + 0.01, camera)


def labelled_frame(depth: np.ndarray, camera: ho.Camera, pixels, side: str) -> np.ndarray | None:
    points = [keypoint_point(depth, camera, uv) for uv in pixels]
    return None if any(p is None for p in points) else np.asarray(ho.hand_frame(*points, side))


def label_uncertainty_deg(depth: np.ndarray, camera: ho.Camera, pixels, errors_px, side: str,
                          rng: np.random.Generator, draws: int = 200) -> float | None:
    """The mean angle the labels' frame turns by when each placed point moves by its error."""
    frame = labelled_frame(depth, camera, pixels, side)
    if frame is None:
        return None
    turns = []
    for _ in range(draws):
        moved = [(u + rng.normal(0, e), v + rng.normal(0, e)) for (u, v), e in zip(pixels, errors_px)]
        other = labelled_frame(depth, camera, moved, side)
        if other is not None:
            turns.append(angle_deg(frame, other))
    return float(np.mean(turns)) if turns else None


def point_at(uv, z: float, camera: ho.Camera) -> np.ndarray:
    """The camera-frame point at pixel ``uv`` and depth ``z`` (the inverse of :func:`pixel_of`)."""
    return np.array([(uv[0] - camera.cx) / camera.fx * z, (uv[1] - camera.cy) / camera.fy * z, z])


def pixel_of(p, camera: ho.Camera) -> np.ndarray:
    return np.array([camera.fx * p[0] / p[2] + camera.cx, camera.fy * p[1] / p[2] + camera.cy])


def mirrored(depth: np.ndarray, camera: ho.Camera):
    w = depth.shape[1]
    cam = ho.Camera(camera.fx, camera.fy, (w - 1) - camera.cx, camera.cy, w, depth.shape[0])
    return np.ascontiguousarray(depth[:, ::-1]), cam


def turned(depth: np.ndarray, camera: ho.Camera, k: int):
    """The frame turned by k·90° (numpy's rot90) and the camera and rotation T that go with it:
    a point p of the old camera is T·p in the new one."""
    d, cam, t = depth, camera, np.eye(3)
    for _ in range(k):
        w = d.shape[1]
        d = np.rot90(d)
        # numpy's rot90: new (u', v') = (v, w - 1 - u): x' = y, y' = -x
        cam = ho.Camera(cam.fy, cam.fx, cam.cy, (w - 1) - cam.cx, d.shape[1], d.shape[0])
        t = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) @ t
    return np.ascontiguousarray(d), cam, t


def surface_residuals_mm(depth: np.ndarray, camera: ho.Camera, joints: np.ndarray) -> list[float]:
    out = []
    h, w = depth.shape
    for j in joints:
        u, v = (int(round(c)) for c in pixel_of(j, camera))
        if 1 <= u < w - 1 and 1 <= v < h - 1:
            window = depth[v - 1:v + 2, u - 1:u + 2]
            window = window[np.isfinite(window)]
            if window.size:
                out.append(1000.0 * (j[2] - float(np.median(window))))
    return out


def checks(est: ho.Estimator, depth: np.ndarray, camera: ho.Camera, side: str, guess: np.ndarray):
    """The three label-free figures of one hand and the published centre's distance to the
    guess's pixel, the labelled centre (None where the estimator gave no answer)."""
    [r] = est.estimate(depth, camera, [ho.Hand(side, guess)])
    if not r.ok:
        return None
    other = "left" if side == "right" else "right"
    md, mc = mirrored(depth, camera)
    [m] = est.estimate(md, mc, [ho.Hand(other, S @ guess)])
    turns = []
    for k in (1, 2, 3):
        td, tc, t = turned(depth, camera, k)
        [q] = est.estimate(td, tc, [ho.Hand(side, t @ guess)])
        if q.ok:
            turns.append(angle_deg(t.T @ q.rotation, r.rotation))
    res = surface_residuals_mm(depth, camera, r.joints) if r.joints is not None else []
    return {
        "result": r,
        "surface_median_mm": float(np.median(res)) if res else None,
        "surface_within": (sum(-10.0 <= x <= 30.0 for x in res) / len(res)) if res else None,
        "mirror_deg": angle_deg(S @ m.rotation @ S, r.rotation) if m.ok else None,
        "turn_deg": float(np.mean(turns)) if turns else None,
        "centre_px": float(np.linalg.norm(pixel_of(r.center, camera) - pixel_of(guess, camera))),
    }


def summarise(rows: list[dict]) -> dict:
    def stat(key):
        vals = [r[key] for r in rows if r is not None and r.get(key) is not None]
        if not vals:
            return None
        return {"mean": float(np.mean(vals)), "median": float(np.median(vals)), "n": len(vals)}

    return {
        "hands": len(rows),
        "answered": sum(r is not None for r in rows),
        "surface_median_mm": stat("surface_median_mm"),
        "surface_within_pct": None if stat("surface_within") is None else {
            k: (100.0 * v if k != "n" else v) for k, v in stat("surface_within").items()},
        "mirror_deg": stat("mirror_deg"),
        "turn_deg": stat("turn_deg"),
        "centre_px": stat("centre_px"),
        "orientation_deg": stat("orientation_deg"),
        "label_uncertainty_deg": stat("label_uncertainty_deg"),
    }


def gallery(items, path: Path, columns: int = 5, size: int = 192) -> None:
    tiles = []
    for depth, camera, r in items:
        tiles.append(viz.hand_closeup(depth, camera, r.center, [r.rotation], size=size,
                                      side_m=0.32, joints=r.joints))
    viz.save_png(str(path), sheet(tiles, columns))


def frame_tile(depth: np.ndarray, found: list, hand, scale: float = 0.5) -> np.ndarray:
    """A whole frame in colour (near red, far blue) at ``scale``: the labelled hand centre a
    white square, each detection a dot, orange for a left hand and cyan for a right one."""
    small = depth[::round(1 / scale), ::round(1 / scale)]
    img = viz._colour(small, 0.3, 1.5)

    def mark(p, colour, r):
        u, v = int(round(p[0] * scale)), int(round(p[1] * scale))
        img[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1] = colour

    if hand is not None:
        u, v = pixel_of(hand, REAL_CAMERA)
        for a, b in (((-1, -1), (1, -1)), ((1, -1), (1, 1)), ((1, 1), (-1, 1)), ((-1, 1), (-1, -1))):
            viz._line(img, ((u + 16 * a[0]) * scale, (v + 16 * a[1]) * scale),
                      ((u + 16 * b[0]) * scale, (v + 16 * b[1]) * scale), (255, 255, 255), 1)
    for d in found:
        mark(d.pixel, (255, 150, 0) if d.side == "left" else (0, 230, 255), 2 + int(3 * d.score))
    return img


def detector_figures(est: ho.Estimator, frames) -> tuple[dict, list]:
    """The detector on each real frame, its hands published as the product publishes them (each
    detection estimated, at the pose stage's centre; one whose estimate fails is dropped):
    whether one lies within 10 cm (4 cm) of the labelled hand centre, its side (the frames show
    a right hand), and the hands elsewhere."""
    rows, tiles = [], []
    labels = labelled_pixels()
    for name, depth in frames:
        hand = labelled_centre(depth, REAL_CAMERA, labels[name])
        # each frame a view of its own: no track carries a side over
        found = [ho.Detection(r.side, r.detection_score, tuple(r.center_px), tuple(r.center), 0)
                 for r in est.estimate(depth, REAL_CAMERA, track=False) if r.ok]
        dist = [None if hand is None else float(np.linalg.norm(np.asarray(d.position) - hand)) for d in found]
        near = [d for d, m in zip(found, dist) if m is not None and m <= 0.10]
        rows.append({"frame": name, "detections": len(found), "hand_found": bool(near),
                     "within_4cm": any(m is not None and m <= 0.04 for m in dist),
                     "side": near[0].side if near else None,
                     "distance_cm": 100.0 * min(m for m in dist if m is not None) if near else None,
                     "elsewhere": len(found) - len(near)})
        tiles.append(frame_tile(depth, found, hand))
    summary = {
        "frames": len(rows),
        "hand_found": sum(r["hand_found"] for r in rows),
        "hand_found_within_4cm": sum(r["within_4cm"] for r in rows),
        "side_right": sum(r["side"] == "right" for r in rows),
        "detections_elsewhere": sum(r["elsewhere"] for r in rows),
        "per_frame": rows,
    }
    return summary, tiles


def sheet(tiles: list, columns: int = 5) -> np.ndarray:
    """Equal tiles on a white sheet, ``columns`` to a row, 4 px apart."""
    h, w = tiles[0].shape[:2]
    rows = math.ceil(len(tiles) / columns)
    out = np.full((rows * (h + 4), columns * (w + 4), 3), 255, dtype=np.uint8)
    for k, tile in enumerate(tiles):
        y, x = divmod(k, columns)
        out[y * (h + 4):y * (h + 4) + h, x * (w + 4):x * (w + 4) + w] = tile
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default=None, help="model folder (default: the shipped models)")
    ap.add_argument("--synthetic", type=int, default=200, help="synthetic SR305 frames")
    ap.add_argument("--seed", type=int, default=1_000_000, help="first synthetic scene seed")
    ap.add_argument("--json", type=Path, required=True)
    ap.add_argument("--report", type=Path)
    ap.add_argument("--gallery", type=Path)
    ap.add_argument("--detector", type=Path,
                    help="also run this hand detector on the real frames (detector.ot)")
    ap.add_argument("--detector-gallery", type=Path,
                    help="the real frames with the detector's hands, as a PNG")
    args = ap.parse_args(argv)

    est = ho.Estimator(models=args.models)
    real_rows, shown = [], []
    labels = labelled_pixels()
    keypoints, errors_px = labelled_keypoints()
    rng = np.random.default_rng(0)
    for name, depth in real_frames():
        guess = labelled_centre(depth, REAL_CAMERA, labels[name])
        row = None if guess is None else checks(est, depth, REAL_CAMERA, "right", guess)
        if row is not None:
            frame = labelled_frame(depth, REAL_CAMERA, keypoints[name], "right")
            row["orientation_deg"] = None if frame is None else angle_deg(frame, row["result"].rotation)
            row["label_uncertainty_deg"] = label_uncertainty_deg(
                depth, REAL_CAMERA, keypoints[name], errors_px, "right", rng)
        real_rows.append(row)
        if row is not None:
            shown.append((depth, REAL_CAMERA, row["result"]))
    synth_rows, synth_err = [], []
    for i in range(args.synthetic):
        depth, labels_i = ho.render_scene(args.seed + i, sensor="sr305")
        cam = labels_i["camera"]
        row = checks(est, depth, cam, labels_i["side"], np.asarray(labels_i["center"]))
        synth_rows.append(row)
        if row is not None:
            synth_err.append(ho.orientation_error_deg(row["result"].rotation, labels_i["rotation"]))
    command = "scripts/real_frames.py " + " ".join(sys.argv[1:] if argv is None else argv)
    figures = {
        "command": command,
        "real": {"frames": "data/real_sr305 (19 RealSense SR305 frames, MIT), hand centres, wrists and finger roots placed by eye",
                 **summarise(real_rows)},
        "synthetic": {"frames": f"sr305 profile, seeds {args.seed}-{args.seed + args.synthetic - 1}",
                      **summarise(synth_rows),
                      "orientation_error_mean_deg": float(np.mean(synth_err)) if synth_err else None},
        "per_frame": [
            None if r is None else {k: v for k, v in r.items() if k != "result"} | {
                "quaternion": list(r["result"].quaternion)}
            for r in real_rows],
    }
    if args.detector:
        det = ho.Estimator(models=args.models, detector=str(args.detector))
        figures["detector"], tiles = detector_figures(det, real_frames())
        figures["detector"]["file"] = str(args.detector)
        if args.detector_gallery:
            viz.save_png(str(args.detector_gallery), sheet(tiles))
    args.json.write_text(json.dumps(figures, indent=1) + "\n")
    if args.gallery:
        gallery(shown, args.gallery)
    if args.report:
        args.report.write_text(markdown(figures))
    print(json.dumps({k: figures[k] for k in ("real", "synthetic")}, indent=1))
    return 0


def markdown(f: dict) -> str:
    def cell(s, key, unit, pct=False):
        v = s.get(key)
        if v is None:
            return "–"
        return f"{v['mean']:.1f}{unit} (median {v['median']:.1f}{unit}, {v['n']} hands)"

    lines = [
        "# Real depth frames",
        "",
        "The shipped default (the dense head) on the 19 real RealSense SR305 frames of "
        "`data/real_sr305/` (one person holding the right hand out at 0.45–0.65 m, MIT; the "
        "folder's README says where they come from) and on synthetic frames of the `sr305` "
        "profile. Each real hand's centre was placed by eye (`data/real_sr305/labels.json`, "
        "good to about 15 px) and is its guess (no tracker); a synthetic hand's guess is its "
        "true centre. The table's figures need no orientation labels; the one below it does. What each figure is: the docstring of "
        "`scripts/real_frames.py`. The synthetic scenes are harder than these real frames "
        "(any orientation, close views, held objects, against one open or spread hand facing "
        "the camera), so a real figure better than the synthetic one is no sign that real "
        "data is easier.",
        "",
        "![the real frames with the estimated axes (x red, y green, z blue) and the voted skeleton]"
        "(real_frames.png)",
        "",
        "| label-free figure | real SR305 frames | synthetic SR305 frames | gap |",
        "|---|---|---|---|",
    ]
    for key, name, unit in (("surface_median_mm", "joints behind the surface (median per hand)", " mm"),
                            ("surface_within_pct", "joints within −10…+30 mm of it", " %"),
                            ("turn_deg", "turn: 90/180/270° frames against turned estimate", "°"),
                            ("centre_px", "published centre to the labelled centre (real: placed by eye, ±15 px)", " px")):
        r, s = f["real"].get(key), f["synthetic"].get(key)
        gap = "–" if r is None or s is None else f"{r['mean'] - s['mean']:+.1f}{unit}"
        lines.append(f"| {name} | {cell(f['real'], key, unit)} | {cell(f['synthetic'], key, unit)} | {gap} |")
    m = f["real"].get("mirror_deg")
    lines.append("")
    if m is not None:
        lines.append(f"Mirror check (a frame flipped left-right, the side swapped, against the mirrored "
                     f"estimate): {m['mean']:.1e}° mean on the real frames; exact by construction, "
                     "since the pipeline mirrors right hands into left ones before its networks.\n")
    o, u = f["real"].get("orientation_deg"), f["real"].get("label_uncertainty_deg")
    if o is not None and u is not None:
        lines.append(f"**Orientation on the real frames, against labels placed by hand.** Each real hand's wrist "
                     "and index- and little-finger roots were placed by eye (`data/real_sr305/keypoints.json`, "
                     "good to about 8 px for the wrist and 5 px for the roots) and read with the frame's depth; "
                     f"the default's rotation lies {o['mean']:.1f}° from the hand frame they make (median "
                     f"{o['median']:.1f}°, {o['n']} hands). The labels are uncertain themselves: their frame turns "
                     f"by {u['mean']:.1f}° (mean) when the placed points move by their stated error, so an exact "
                     "estimator would score about that much here.\n")
    lines.append(f"Hands answered: {f['real']['answered']} of {f['real']['hands']} real, "
                 f"{f['synthetic']['answered']} of {f['synthetic']['hands']} synthetic; the synthetic "
                 f"hands' orientation error against their labels: "
                 f"{f['synthetic']['orientation_error_mean_deg']:.1f}° mean.\n")
    d = f.get("detector")
    if d is not None:
        lines.append(f"**The hand detector** (`{d['file']}`) on the same real frames, without their "
                     f"labels, its hands published as the product publishes them (each detection at the pose "
                     f"stage's centre): one lies within 10 cm of the labelled centre in {d['hand_found']} of "
                     f"{d['frames']} frames (within 4 cm in {d['hand_found_within_4cm']}), named the right "
                     f"hand in {d['side_right']} of those; {d['detections_elsewhere']} hands lie "
                     "elsewhere (heads, the clutter at the frame's border).\n")
        lines.append("![the real frames with the detector's hands: the labelled centre a white square, "
                     "each published hand a dot, orange left, cyan right](real_frames_detector.png)\n")
    lines.append(f"`{f['command']}`\n")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
