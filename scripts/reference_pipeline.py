#!/usr/bin/env python3
"""The hand_orientation pipeline as a user would otherwise write it: rosbag + tf2 + numpy +
PyTorch (Debian's torch), the same weights (models/*.ot), the same preprocessing (read from the
models' .json). `hand_orientation bench` runs it in the same session and reports the ratio.

Per frame, like `hand_orientation bench` does for the Rust pipeline: deserialise the
sensor_msgs/Image bytes, look the tracker's hands up in a tf2 buffer at the image stamp, cut
the localization crop of every hand (metric box, 3×3-sample median, depth window, right hands
mirrored), one batched forward, refined centre, hand depth (quantile), pose crop, one batched
forward of each pose head, then its rotation: rot6d by Gram–Schmidt with mirror and ray rotation
undone; dense by the weighted votes of every cell for every joint, the joints back in the
camera frame and the canonical palm aligned to the voted one (Umeyama), the voted centre
published; with two heads (dense:16+rot6d) the rotation nearest the weighted mean of their
matrices (no weight is 1). Then
build and
serialise HandOrientationArray + TFMessage. Timed per stage; results of the last pass are
written for the agreement check.

    python3 scripts/reference_pipeline.py --bag bags/demo.bag --models models --json out.json
    [--head dense:16+rot6d|dense+rot6d|dense|rot6d] [--threads 2] [--repeat 5] [--optimize]
    (--optimize: torch.jit.optimize_for_inference)

OpenBLAS gets one thread (OPENBLAS_NUM_THREADS=1 unless already set), as a careful user would
set it: Debian's OpenBLAS keeps threads of its own that spin beside torch's OpenMP threads and
made this reference 4 ms slower per frame (p50 24.0 instead of 20.4 ms, p99 111 instead of 23
ms), the same trouble the Rust pipeline avoids by keeping OpenBLAS out of inference
(docs/performance.md).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy and torch load OpenBLAS

import argparse
import io
import json
import time
from pathlib import Path

import numpy as np
import tf2_ros
import torch
from torch import nn
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import Image
from tf2_msgs.msg import TFMessage
from hand_orientation_msgs.msg import HandOrientation, HandOrientationArray

from bag_frames import HANDS, read_bag

CROP = 64


class DenseVotes(nn.Module):
    """The dense network's voting (estimator_core's DenseNet::vote): per cell of the 16×16 grid
    and joint an offset and a weight logit; joints = softmax-weighted votes over the cells with
    depth; spreads in metres. Outputs [n, 4·J]: joints (crop x, y, window depth), spreads."""

    def __init__(self, trunk: nn.Module, half_side_m: float, joints: int):
        super().__init__()
        self.trunk, self.joints = trunk, joints
        grid = (torch.arange(16, dtype=torch.float32) + 0.5) * 2.0 / 16 - 1.0
        ys, xs = torch.meshgrid(grid, grid, indexing="ij")
        self.register_buffer("grid", torch.stack([xs.reshape(-1), ys.reshape(-1)]).reshape(1, 1, 2, 256))
        self.register_buffer("offset_scale", torch.tensor([1.0, 1.0, 0.12]).reshape(1, 1, 3, 1))
        self.register_buffer("to_metres", torch.tensor([half_side_m, half_side_m, 1.0]).reshape(1, 1, 3, 1))

    def forward(self, xs: torch.Tensor) -> torch.Tensor:
        n, j = xs.shape[0], self.joints
        out = self.trunk((xs - 0.5) * 2.0).reshape(n, 4 * j, 256)
        offsets, logits = out[:, : 3 * j].reshape(n, j, 3, 256), out[:, 3 * j :]
        depth = -torch.nn.functional.max_pool2d(-xs, 4).reshape(n, 1, 1, 256)
        foreground = (depth < 0.99).float().reshape(n, 1, 256)
        votes = torch.cat([self.grid.expand(n, 1, 2, 256), depth], 2) + offsets * self.offset_scale
        weights = torch.softmax(logits + (foreground - 1.0) * 1e4, -1)
        joints = (votes * weights.unsqueeze(2)).sum(-1)
        deviation = (votes - joints.unsqueeze(-1)) * self.to_metres
        spread = ((deviation.square().sum(2) * weights).sum(-1) + 1e-12).sqrt()
        return torch.cat([joints.reshape(n, 3 * j), spread], 1)


def load_net(path: Path, optimize: bool):
    """The network of a tch VarStore file as PyTorch modules: the thesis-shaped nn.Sequential,
    or the dense network (its convolutions, then DenseVotes)."""
    meta = json.loads(path.with_suffix(".json").read_text())
    state = torch.jit.load(str(path)).state_dict()
    # as the Rust inference form does (NEGLIGIBLE_WEIGHT): weights below 1e-30, many of them
    # denormal, are zero, so neither side pays for denormal arithmetic
    state = {k: v * (v.abs() >= 1e-30) if v.is_floating_point() else v for k, v in state.items()}
    dense = meta.get("head") == "dense"
    dilations = meta.get("conv_dilations") or [1] * len(meta["conv_channels"])
    layers, channels = [], 1
    for i, (c, k) in enumerate(zip(meta["conv_channels"], meta["conv_kernels"])):
        d = dilations[i] if dense else 1
        conv = nn.Conv2d(channels, c, k, padding=d * (k // 2), dilation=d, bias=False)
        bn = nn.BatchNorm2d(c)
        conv.weight.data = state[f"conv{i}|weight"]
        for name in ("weight", "bias", "running_mean", "running_var"):
            getattr(bn, name).data = state[f"bn{i}|{name}"]
        layers += [conv, bn, nn.ReLU()] + ([nn.MaxPool2d(2)] if not dense or i < 2 else [])
        channels = c
    if dense:
        head = nn.Conv2d(channels, state["votes|weight"].shape[0], 1)
        head.weight.data, head.bias.data = state["votes|weight"], state["votes|bias"]
        joints = head.weight.shape[0] // 4
        net = DenseVotes(nn.Sequential(*layers, head), meta["preprocess"]["pose_side_m"] / 2.0, joints).eval()
        if optimize:
            net = torch.jit.optimize_for_inference(torch.jit.script(net))

        def forward_dense(crops: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return net(torch.from_numpy(crops).reshape(-1, 1, CROP, CROP)).numpy()

        return forward_dense, dict(meta["preprocess"], canonical_joints=meta["canonical_joints"],
                                   palm_fit_weights=meta.get("palm_fit_weights", [1.0] * len(PALM)))
    fc1 = nn.Linear(state["fc1|weight"].shape[1], meta["fc_width"])
    fc2 = nn.Linear(meta["fc_width"], state["fc2|weight"].shape[0])
    for fc, name in ((fc1, "fc1"), (fc2, "fc2")):
        fc.weight.data, fc.bias.data = state[f"{name}|weight"], state[f"{name}|bias"]
    net = nn.Sequential(*layers, nn.Flatten(), fc1, nn.ReLU(), fc2).eval()
    if optimize:
        net = torch.jit.optimize_for_inference(torch.jit.script(net))

    def forward(crops: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = torch.from_numpy(crops).reshape(-1, 1, CROP, CROP)
            return net((x - 0.5) * 2.0).numpy()

    return forward, meta["preprocess"]


def rust_round(v):
    """f64::round (half away from zero), not numpy's half-to-even."""
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


def crop(depth: np.ndarray, center, size) -> np.ndarray:
    """64×64 median of 3×3 nearest samples per cell (NaN invalid), an upright box."""
    h, w = depth.shape
    cell = np.asarray(size) / CROP
    n = 3 if cell.max() > 1.0 else 1
    step = cell / n
    grid = (np.arange(CROP) + 0.5) * 2.0 / CROP - 1.0
    offsets = (np.arange(n) - (n - 1) * 0.5)
    xs = np.floor(center[0] + grid[:, None] * size[0] * 0.5 + offsets[None, :] * step[0] + 0.5).astype(np.int64)
    ys = np.floor(center[1] + grid[:, None] * size[1] * 0.5 + offsets[None, :] * step[1] + 0.5).astype(np.int64)
    inside_x, inside_y = (xs >= 0) & (xs < w), (ys >= 0) & (ys < h)
    samples = depth[np.clip(ys, 0, h - 1)[:, None, :, None], np.clip(xs, 0, w - 1)[None, :, None, :]]
    samples = np.where(inside_y[:, None, :, None] & inside_x[None, :, None, :], samples, np.nan).reshape(CROP, CROP, n * n)
    valid = np.isfinite(samples).sum(axis=-1)
    ordered = np.sort(samples, axis=-1)  # NaN last
    median = np.take_along_axis(ordered, np.minimum(valid // 2, n * n - 1)[..., None], axis=-1)[..., 0]
    return np.where((2 * valid < n * n) | (valid == 0), np.nan, median).astype(np.float32)


def crop_turned(depth: np.ndarray, center, size, angle: float) -> np.ndarray:
    """crop() of a box turned in-plane by `angle` (radians) about its centre, the samples
    placed with the arithmetic of estimator_core's crop_with."""
    if angle == 0.0:
        return crop(depth, center, size)
    h, w = depth.shape
    cell = np.asarray(size, dtype=np.float64) / CROP
    n = 3 if cell.max() > 1.0 else 1
    c, s = np.cos(angle), np.sin(angle)
    step_x = np.array([c * cell[0] / n, s * cell[0] / n])
    step_y = np.array([-s * cell[1] / n, c * cell[1] / n])
    first = -(step_x + step_y) * ((n - 1) * 0.5)
    grid = (np.arange(CROP) + 0.5) * 2.0 / CROP - 1.0
    gx, gy = grid[None, :] * size[0] * 0.5, grid[:, None] * size[1] * 0.5
    sx = center[0] + (c * gx + -s * gy) + first[0]
    sy = center[1] + (s * gx + c * gy) + first[1]
    i = np.arange(n)[None, None, None, :]
    j = np.arange(n)[None, None, :, None]
    px = np.floor(sx[..., None, None] + step_x[0] * i + step_y[0] * j + 0.5).astype(np.int64)
    py = np.floor(sy[..., None, None] + step_x[1] * i + step_y[1] * j + 0.5).astype(np.int64)
    inside = (px >= 0) & (py >= 0) & (px < w) & (py < h)
    samples = depth[np.clip(py, 0, h - 1), np.clip(px, 0, w - 1)]
    samples = np.where(inside, samples, np.nan).reshape(CROP, CROP, n * n)
    valid = np.isfinite(samples).sum(axis=-1)
    ordered = np.sort(samples, axis=-1)
    median = np.take_along_axis(ordered, np.minimum(valid // 2, n * n - 1)[..., None], axis=-1)[..., 0]
    return np.where((2 * valid < n * n) | (valid == 0), np.nan, median).astype(np.float32)


def principal_axis_turn(pixels: np.ndarray, background: float) -> float:
    """estimator_core's principal_axis_turn: the box turn in (-90°, 90°] that makes the principal
    axis of the crop's foreground within its inscribed circle vertical (0 with fewer than 3
    foreground cells)."""
    ys, xs = np.nonzero(np.isfinite(pixels) & (pixels != background))
    xs, ys = xs + 0.5 - CROP / 2, ys + 0.5 - CROP / 2
    inside = xs * xs + ys * ys <= (CROP / 2) ** 2
    xs, ys = xs[inside], ys[inside]
    if len(xs) < 3:
        return 0.0
    mx, my = xs.mean(), ys.mean()
    cxx, cyy, cxy = (xs * xs).mean() - mx * mx, (ys * ys).mean() - my * my, (xs * ys).mean() - mx * my
    turn = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy) - np.pi / 2
    return float(turn + np.pi if turn <= -np.pi / 2 else turn)


def window(c: np.ndarray, reference_m: float, win: dict, right: bool) -> np.ndarray:
    v = c + np.float32(win["center_m"] - reference_m)
    with np.errstate(invalid="ignore"):
        out = np.where((v >= win["near_m"]) & (v <= win["far_m"]), v, win["background"]).astype(np.float32)
    return out[:, ::-1] if right else out


def metric_size(cam, side_m, depth_m):
    return np.array([cam["fx"] * side_m / depth_m, cam["fy"] * side_m / depth_m])


def rotation_from_6d(raw):
    a, b = raw[:3].astype(np.float64), raw[3:6].astype(np.float64)
    b1 = a / np.linalg.norm(a)
    b2 = b - b1 * (b1 @ b)
    b2 /= np.linalg.norm(b2)
    return np.stack([b1, b2, np.cross(b1, b2)], axis=1)


def camera_from_ray(cam, px):
    ray = np.array([(px[0] - cam["cx"]) / cam["fx"], (px[1] - cam["cy"]) / cam["fy"], 1.0])
    ray /= np.linalg.norm(ray)
    axis = np.cross([0.0, 0.0, 1.0], ray)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    angle = np.arctan2(s, ray[2])
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def quaternion_xyzw(r):
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    if w > 1e-6:
        return np.array([(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w), w])
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = np.sqrt(max(0.0, 1.0 + r[i, i] - r[j, j] - r[k, k])) * 2.0
    q = np.zeros(4)
    q[i], q[j], q[k], q[3] = s / 4.0, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s, (r[k, j] - r[j, k]) / s
    return q


MIRROR = np.diag([-1.0, 1.0, 1.0])
# the rigid palm: the wrist, and the metacarpal and proximal joints of the four long fingers
PALM = [0, 5, 6, 10, 11, 15, 16, 20, 21]


def align_rotation(source: np.ndarray, target: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Rotation of the best weighted similarity transform from `source` onto `target` (Umeyama)."""
    w = weights / weights.sum()
    a, b = source - w @ source, target - w @ target
    u, _, vt = np.linalg.svd((b * w[:, None]).T @ a)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ d @ vt


def about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def dense_rotation(raw, cam, centre, size, hand_m, right, turn, pre):
    """Camera-frame joints from the dense output (crop units, mirrored for right hands, in a box
    turned by `turn`), then the rotation that aligns the canonical palm (a left hand; x mirrored
    for a right one), each palm joint weighted as the network's metadata says."""
    j = raw[: 3 * len(pre["canonical_joints"])].reshape(-1, 3).astype(np.float64)
    x = (-j[:, 0] if right else j[:, 0]) * size[0] * 0.5
    y = j[:, 1] * size[1] * 0.5
    c, s = np.cos(turn), np.sin(turn)
    u = centre[0] + (c * x - s * y)
    v = centre[1] + (s * x + c * y)
    z = j[:, 2] - pre["pose_window"]["center_m"] + hand_m
    points = np.stack([(u - cam["cx"]) * z / cam["fx"], (v - cam["cy"]) * z / cam["fy"], z], 1)
    canonical = np.asarray(pre["canonical_joints"], dtype=np.float64)
    if right:
        canonical = canonical @ MIRROR
    weights = np.asarray(pre["palm_fit_weights"], dtype=np.float64)
    return align_rotation(canonical[PALM], points[PALM], weights), points


def geodesic_deg(a, b):
    """The angle (degrees) of the rotation between a and b."""
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1.0) / 2.0, -1.0, 1.0))))


def nearest_rotation(m):
    """The rotation nearest (Frobenius) to m: the chordal mean of the matrices summed in m."""
    u, _, vt = np.linalg.svd(m)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ d @ vt


def process(raw: bytes, cam, buffer, loc, poses, pre, times):
    head = pre["head"]
    t = time.perf_counter()
    image = Image().deserialize(raw)
    mm = np.frombuffer(image.data, dtype="<u2").reshape(image.height, image.width)
    depth = np.where(mm > 0, mm.astype(np.float32) / 1000.0, np.nan).astype(np.float32)
    times["decode_ms"] += time.perf_counter() - t

    t = time.perf_counter()
    guesses = []
    for frame in HANDS:
        try:
            tr = buffer.lookup_transform_core(image.header.frame_id, frame, image.header.stamp).transform.translation
        except tf2_ros.TransformException:
            continue
        guesses.append((frame, np.array([tr.x, tr.y, tr.z])))
    times["tf_lookup_ms"] += time.perf_counter() - t

    t = time.perf_counter()
    loc_inputs, located = [], []
    for frame, p in guesses:
        if p[2] <= 0.05:
            continue
        px = np.array([cam["fx"] * p[0] / p[2] + cam["cx"], cam["fy"] * p[1] / p[2] + cam["cy"]])
        if not (-0.5 <= px[0] < cam["width"] - 0.5 and -0.5 <= px[1] < cam["height"] - 0.5):
            continue
        size = metric_size(cam, pre["localization_box"]["metric"]["side_m"], p[2])
        right = "right" in frame
        loc_inputs.append(window(crop(depth, px, size), p[2], pre["localization_window"], right))
        located.append((frame, p, px, size, right))
    times["localization_crop_ms"] += time.perf_counter() - t
    if not located:
        return []
    t = time.perf_counter()
    centres = loc(np.stack(loc_inputs))
    times["localization_forward_ms"] += time.perf_counter() - t

    t = time.perf_counter()
    pose_inputs, hands = [], []
    for (frame, p, px, size, right), xy in zip(located, centres.astype(np.float64)):
        cx = -xy[0] if right else xy[0]
        centre = px + np.array([cx * size[0], xy[1] * size[1]]) * 0.5
        u, v = int(rust_round(centre[0])), int(rust_round(centre[1]))

        def depths_within(radius_m, band=None):
            r = int(max(1.0, rust_round((cam["fx"] + cam["fy"]) * 0.5 * radius_m / max(p[2], 0.1))))
            patch = depth[max(v - r, 0):max(v + r + 1, 0), max(u - r, 0):max(u + r + 1, 0)]
            values = patch[np.isfinite(patch)]
            if band is not None:
                values = values[(values >= np.float32(band[0])) & (values <= np.float32(band[1]))]
            if len(values) < 3:
                return None
            return float(np.sort(values)[int(rust_round((len(values) - 1) * pre["hand_depth_quantile"]))])

        hand_m = depths_within(pre["hand_depth_radius_m"])
        gate = pre["hand_depth_gate_m"]
        if gate > 0 and (hand_m is None or abs(hand_m - p[2]) > gate):
            # an occluder or the background at the centre: the hand's depth near the tracker's
            gated = depths_within(pre["pose_side_m"] / 4, (p[2] - gate, p[2] + gate))
            hand_m = gated if gated is not None else hand_m
        if hand_m is None:
            continue
        size = metric_size(cam, pre["pose_side_m"], hand_m)
        turn = 0.0
        if pre.get("pose_align") == "principal_axis":
            upright = window(crop(depth, centre, size), hand_m, pre["pose_window"], False)
            turn = principal_axis_turn(upright, pre["pose_window"]["background"])
        pose_inputs.append(window(crop_turned(depth, centre, size, turn), hand_m, pre["pose_window"], right))
        hands.append((frame, p, centre, hand_m, right, turn))
    times["pose_crop_ms"] += time.perf_counter() - t
    if not hands:
        return []
    t = time.perf_counter()
    batch = np.stack(pose_inputs)
    raws = [(name, net(batch)) for name, net in poses]
    times["pose_forward_ms"] += time.perf_counter() - t

    t = time.perf_counter()

    def heads_of(raws, i, centre, hand_m, right, turn):
        """Each head's camera-frame rotation for crop i (in a box turned by `turn`), and the
        dense head's joints."""
        rotations, joints = [], None
        for name, raw in raws:
            if name == "dense":
                size = metric_size(cam, pre["pose_side_m"], hand_m)
                r, joints = dense_rotation(raw[i], cam, centre, size, hand_m, right, turn, pre)
            else:
                r = rotation_from_6d(raw[i])
                if right:
                    r = MIRROR @ r @ MIRROR
                r = camera_from_ray(cam, centre) @ about_z(turn) @ r
            rotations.append(r)
        return rotations, joints

    first = [heads_of(raws, i, centre, hand_m, right, turn) for i, (_, _, centre, hand_m, right, turn) in enumerate(hands)]
    times["decode_heads_ms"] += time.perf_counter() - t
    # the second view (the crop turned by 180 degrees) for the hands whose heads disagree
    second = {}
    limit = pre.get("second_view_above_deg")
    if limit is not None and len(poses) > 1:
        t = time.perf_counter()
        wanted = [i for i, (rotations, _) in enumerate(first) if max(geodesic_deg(a, b) for a in rotations for b in rotations) > limit]
        crops = [window(crop_turned(depth, hands[i][2], metric_size(cam, pre["pose_side_m"], hands[i][3]), hands[i][5] + np.pi), hands[i][3], pre["pose_window"], hands[i][4])
                 for i in wanted]
        times["pose_crop_ms"] += time.perf_counter() - t
        if wanted:
            t = time.perf_counter()
            batch = np.stack(crops)
            raws2 = [(name, net(batch)) for name, net in poses]
            times["pose_forward_ms"] += time.perf_counter() - t
            t = time.perf_counter()
            for k, i in enumerate(wanted):
                _, _, centre, hand_m, right, turn = hands[i]
                second[i] = heads_of(raws2, k, centre, hand_m, right, turn + np.pi)
            times["decode_heads_ms"] += time.perf_counter() - t

    t = time.perf_counter()
    results = []
    for i, ((frame, p, centre, hand_m, right, turn), pixels) in enumerate(zip(hands, pose_inputs)):
        centre_m = np.array([(centre[0] - cam["cx"]) * hand_m / cam["fx"], (centre[1] - cam["cy"]) * hand_m / cam["fy"], hand_m])
        rotations, joints = first[i]
        if i in second:
            # each head's two views: the rotation nearest their mean, the joints averaged
            rotations = [nearest_rotation(a + b) for a, b in zip(rotations, second[i][0])]
            joints = None if joints is None else (joints + second[i][1]) / 2.0
        # the published centre: the voted midpoint of the middle and ring fingers' roots
        voted = None if joints is None else (joints[11] + joints[16]) / 2.0
        r = rotations[0] if len(rotations) == 1 else nearest_rotation(sum(w * a for w, a in zip(pre["head_weights"], rotations)))
        if voted is not None:
            px = np.array([cam["fx"] * voted[0] / voted[2] + cam["cx"], cam["fy"] * voted[1] / voted[2] + cam["cy"]])
            if voted[2] > 0 and -0.5 <= px[0] < cam["width"] - 0.5 and -0.5 <= px[1] < cam["height"] - 0.5:
                centre, centre_m = px, voted
        results.append((frame, p, centre, centre_m, quaternion_xyzw(r), float(min(1.0, (pixels < 1.0).mean() / 0.25))))
    times["decode_heads_ms"] += time.perf_counter() - t

    t = time.perf_counter()
    array = HandOrientationArray()
    array.header = image.header
    tf = TFMessage()
    for frame, p, centre, centre_m, q, confidence in results:
        h = HandOrientation(side="right" if "right" in frame else "left", user_id=int(frame[-1]), tracker_frame=frame,
                            frame=frame + "_orientation", center_u=centre[0], center_v=centre[1], head=head,
                            confidence=confidence)
        h.tracker_position.x, h.tracker_position.y, h.tracker_position.z = p
        h.center.x, h.center.y, h.center.z = centre_m
        h.orientation.x, h.orientation.y, h.orientation.z, h.orientation.w = q
        array.hands.append(h)
        ts = TransformStamped()
        ts.header = image.header
        ts.child_frame_id = h.frame
        ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = centre_m
        ts.transform.rotation = h.orientation
        tf.transforms.append(ts)
    out = io.BytesIO()
    array.serialize(out)
    tf.serialize(out)
    times["output_ms"] += time.perf_counter() - t
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bag", required=True, type=Path)
    ap.add_argument("--models", required=True, type=Path)
    ap.add_argument("--head", default="dense",
                    help="rot6d, dense, or both joined by + (the mean of their rotations), each with an optional :weight")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--optimize", action="store_true", help="torch.jit.optimize_for_inference (oneDNN, folded batch norm)")
    ap.add_argument("--second-view-above", type=float, default=None,
                    help="degrees: a hand whose heads disagree by more also gets its pose crop turned by 180 degrees (default: never)")
    ap.add_argument("--json", required=True, type=Path)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    loc, pre = load_net(args.models / "localization.ot", args.optimize)
    terms = [t.partition(":") for t in args.head.split("+")]
    names = [name for name, _, _ in terms]
    try:
        weights = [float(w) if sep else 1.0 for _, sep, w in terms]
    except ValueError:
        weights = []
    if (len(set(names)) != len(names) or not set(names) <= {"rot6d", "dense"}
            or len(weights) != len(names) or not all(0.0 < w <= 100.0 for w in weights)):
        ap.error(f"--head: rot6d, dense or both joined by +, each with an optional :weight, not {args.head}")
    loaded = [(name, load_net(args.models / f"pose_{name}.ot", args.optimize)) for name in names]
    poses = [(name, net) for name, (net, _) in loaded]
    pose_pre = loaded[0][1][1]
    pre = dict(pre, pose_side_m=pose_pre["pose_side_m"], pose_window=pose_pre["pose_window"],
               hand_depth_radius_m=pose_pre["hand_depth_radius_m"], hand_depth_quantile=pose_pre["hand_depth_quantile"],
               # absent from models saved before it existed: the Rust Preprocess's default
               hand_depth_gate_m=pose_pre.get("hand_depth_gate_m", 0.1),
               # as the Rust estimator: where one head was trained on aligned boxes, all see them
               pose_align="principal_axis" if any(p.get("pose_align") == "principal_axis" for _, (_, p) in loaded) else "none",
               head=args.head, head_weights=weights, second_view_above_deg=args.second_view_above, canonical_joints=dict(loaded)["dense"][1].get("canonical_joints") if "dense" in names else None,
               palm_fit_weights=dict(loaded)["dense"][1].get("palm_fit_weights") if "dense" in names else None)

    buffer, info, _, images = read_bag(args.bag)
    cam = dict(fx=info.K[0], fy=info.K[4], cx=info.K[2], cy=info.K[5], width=info.width, height=info.height)

    latencies, hands, last = [], [], []
    totals = dict.fromkeys(["decode_ms", "tf_lookup_ms", "localization_crop_ms", "localization_forward_ms", "pose_crop_ms",
                            "pose_forward_ms", "decode_heads_ms", "output_ms"], 0.0)
    for rep in range(args.repeat + 1):
        times = dict.fromkeys(totals, 0.0)
        for raw in images:
            t = time.perf_counter()
            results = process(raw, cam, buffer, loc, poses, pre, times)
            elapsed = (time.perf_counter() - t) * 1e3
            if rep == 0:
                continue  # warm-up
            latencies.append(elapsed)
            hands.append(len(results))
            if rep == args.repeat:
                last.append([{"tracker_frame": f, "orientation_xyzw": list(map(float, q)), "center_px": list(map(float, c))}
                             for f, _, c, _, q, _ in results])
        if rep > 0:
            for k in totals:
                totals[k] += times[k]
    lat = np.array(latencies)
    n = len(latencies)
    report = {
        "latency_ms": {"p50": float(np.percentile(lat, 50, method="closest_observation")),
                       "p95": float(np.percentile(lat, 95, method="closest_observation")),
                       "p99": float(np.percentile(lat, 99, method="closest_observation")), "mean": float(lat.mean())},
        "fps": float(1000.0 / lat.mean()),
        "frames": n,
        "hands_per_frame": float(np.mean(hands)),
        "stages_ms": {k: v * 1e3 / n for k, v in totals.items()},
        "head": args.head,
        "torch": {"version": torch.__version__, "threads": torch.get_num_threads(), "optimize_for_inference": args.optimize},
        "results": last,
    }
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    print(f"reference: p50 {report['latency_ms']['p50']:.2f} ms over {n} frames, {report['hands_per_frame']:.1f} hands per frame")


if __name__ == "__main__":
    main()
