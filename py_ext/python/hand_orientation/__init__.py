"""Hand orientation from depth images — the Rust core of hand_orientation, for rospy and notebooks.

Conventions
-----------
* Camera frame: the ROS optical frame (x right, y down, z forward), metres.
* Quaternions are ``(x, y, z, w)`` — ROS's order (``geometry_msgs/Quaternion``,
  ``tf.transformations``) — and rotate hand coordinates into the camera frame.
* Hand frame (both sides right-handed): ``y`` from the wrist towards the fingers, ``z`` out of
  the palm, ``x = y × z`` (towards the thumb on a right hand, the little finger on a left one).

Quick start::

    import hand_orientation as ho
    est = ho.Estimator()                         # the shipped models
    depth, labels = ho.render_scene(seed=3)      # a synthetic frame (float32 metres)
    [hand] = est.estimate(depth, ho.Camera.xtion_vga(),
                          [ho.Hand(labels["side"], labels["tracker_guess"])])
    print(hand.quaternion, hand.center, hand.confidence)

With rospy, :func:`depth_from_image`, :func:`camera_from_info` and :func:`hands_from_tf` turn
``sensor_msgs/Image``, ``sensor_msgs/CameraInfo`` and a ``tf2_ros.Buffer`` into the arguments
of :meth:`Estimator.estimate`; :meth:`Estimator.estimate_ros` does all three.
"""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from . import _native
from ._native import (
    DEFAULT_HEAD,
    BLEND_HEAD,
    DEFAULT_SECOND_VIEW_ABOVE,
    JOINT_NAMES,
    JOINT_PARENTS,
    PALM_JOINTS,
    MAX_HANDS,
    DISTINCT_HANDS_M,
    SENSORS,
    CameraError,
    Error,
    InputError,
    ModelError,
    __version__,
    geodesic_deg,
    hand_frame,
    localization_error,
    orientation_error_deg,
    project,
    read_depth_png,
    unproject,
)

# the most guesses one call takes (the first MAX_HANDS are estimated, the rest get an error)
_MAX_GUESSES = 4096

__all__ = [
    "__version__",
    "DEFAULT_HEAD",
    "BLEND_HEAD",
    "DEFAULT_SECOND_VIEW_ABOVE",
    "shipped_models",
    "JOINT_NAMES",
    "JOINT_PARENTS",
    "PALM_JOINTS",
    "MAX_HANDS",
    "DISTINCT_HANDS_M",
    "SENSORS",
    "read_depth_png",
    "Camera",
    "Detection",
    "render_people",
    "Hand",
    "HandResult",
    "Estimator",
    "Error",
    "InputError",
    "CameraError",
    "ModelError",
    "render_scene",
    "depth_from_image",
    "camera_from_info",
    "hands_from_tf",
    "project",
    "unproject",
    "orientation_error_deg",
    "geodesic_deg",
    "hand_frame",
    "localization_error",
]


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics in pixels, the image size (``None``: the depth array's, where one is
    given) and the lens distortion as a ``sensor_msgs/CameraInfo`` gives it
    (``distortion_model`` ``"plumb_bob"`` or ``"rational_polynomial"`` and its coefficients
    ``D``; empty or all-zero ``D``: a rectified image). A distorted image (the Azure Kinect
    driver's raw depth) is resampled onto the pinhole camera of the same intrinsics before the
    networks see it, as the node does."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: Optional[int] = None
    height: Optional[int] = None
    distortion_model: str = ""
    D: tuple = ()

    @staticmethod
    def xtion_vga() -> "Camera":
        """The Asus Xtion / Kinect v1 depth camera at 640×480 (the synthetic data's camera)."""
        return Camera(570.3422, 570.3422, 319.5, 239.5, 640, 480)

    @staticmethod
    def of(camera: Any) -> "Camera":
        """A :class:`Camera` from a Camera, a dict (fx, fy, cx, cy, width, height[,
        distortion_model, D]), a
        ``sensor_msgs/CameraInfo`` (its ``K``) or any object with those attributes.
        Raises :class:`CameraError` for anything else, or for values that are not numbers."""
        try:
            if isinstance(camera, Camera):
                cam = camera
            elif isinstance(camera, Mapping):
                try:
                    cam = Camera(float(camera["fx"]), float(camera["fy"]), float(camera["cx"]), float(camera["cy"]),
                                 _size(camera.get("width")), _size(camera.get("height")),
                                 str(camera.get("distortion_model", "")), tuple(camera.get("D", ())))
                except KeyError as e:
                    raise CameraError(f"camera dict lacks {e.args[0]!r} (needs fx, fy, cx, cy; width, height)") from None
            elif hasattr(camera, "K") and hasattr(camera, "width"):
                return camera_from_info(camera)
            elif all(hasattr(camera, a) for a in ("fx", "fy", "cx", "cy")):
                cam = Camera(float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy),
                             _size(getattr(camera, "width", None)), _size(getattr(camera, "height", None)))
            elif isinstance(camera, (tuple, list)) and len(camera) in (4, 6):
                cam = Camera(*camera)
            else:
                raise CameraError(f"cannot read camera intrinsics from {type(camera).__name__}")
            cam._tuple()
            return cam
        except (TypeError, ValueError, OverflowError) as e:
            raise CameraError(f"camera intrinsics are not numbers: {e}") from None

    def sized(self, shape: Sequence[int]) -> "Camera":
        """This camera with the image size of an array of ``shape`` (rows, columns) where its
        own is not set."""
        rows, cols = int(shape[0]), int(shape[1])
        return Camera(self.fx, self.fy, self.cx, self.cy,
                      cols if self.width is None else self.width,
                      rows if self.height is None else self.height,
                      self.distortion_model, self.D)

    def _distortion(self):
        """``(distortion_model, D)`` for the native layer, or ``None`` without distortion."""
        try:
            d = [float(c) for c in self.D]
        except (TypeError, ValueError, OverflowError) as e:
            raise CameraError(f"distortion coefficients D are not numbers: {e}") from None
        if not any(d):
            return None
        if len(d) > 64:
            raise CameraError(f"{len(d)} distortion coefficients: a camera_info has at most 8 non-zero")
        if not isinstance(self.distortion_model, str):
            raise CameraError(f"distortion_model must be a str, not {type(self.distortion_model).__name__}")
        _check_text("distortion_model", self.distortion_model)
        return (self.distortion_model, d)

    def _tuple(self):
        # a camera without a size is 640×480 only where no array tells it (project, unproject)
        width = 640 if self.width is None else _size(self.width)
        height = 480 if self.height is None else _size(self.height)
        return (float(self.fx), float(self.fy), float(self.cx), float(self.cy), int(width), int(height))


def _check_text(name: str, text: Any) -> None:
    """A str argument the native layer can take: encodable as UTF-8 (no lone surrogates)."""
    if isinstance(text, str):
        try:
            text.encode("utf-8")
        except UnicodeEncodeError:
            raise InputError(f"{name} is not valid text (a lone surrogate): {text!r}"[:200]) from None


def _size(value: Any) -> Optional[int]:
    """An image size: None, or a whole number of pixels (640.0 is 640; 640.7 is refused)."""
    if value is None:
        return None
    if isinstance(value, bool):
        raise CameraError(f"an image size is a whole number of pixels, not {value!r}")
    n = int(value)
    if n != value or not 0 < n < 1 << 31:
        raise CameraError(f"an image size is a whole number of pixels from 1 to 2³¹ − 1, not {value!r}")
    return n


def shipped_models() -> Optional[str]:
    """The shipped model folder: ``$HAND_ORIENTATION_MODELS`` if set, else ``models/`` in this
    package or in a folder above it (a checkout's, for an editable install), else ``None`` (the
    native module then looks beside the executable and on the ROS package path)."""
    import os
    from pathlib import Path

    if "HAND_ORIENTATION_MODELS" in os.environ:
        return os.environ["HAND_ORIENTATION_MODELS"]
    for folder in Path(__file__).resolve().parents:
        if (folder / "models" / "localization.json").is_file():
            return str(folder / "models")
    return None


def _checked_int(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int in [low, high], else InputError (never OverflowError or TypeError)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, not {value!r}")
    if not low <= int(value) <= high:
        raise InputError(f"{name} must be {low} to {high}, not {value}")
    return int(value)


@dataclass(frozen=True)
class Hand:
    """An initial guess: the tracker's hand position in the camera frame (metres)."""

    side: str
    position: Sequence[float]
    user_id: int = 0
    tracker_frame: str = ""

    @staticmethod
    def of(hand: Any) -> "Hand":
        """A :class:`Hand` from a Hand, a dict (side, position[, user_id, tracker_frame]) or a
        tuple (side, position[, user_id]). Raises :class:`InputError` for anything else, a side
        that is not a string or a position that is not three numbers."""
        what = "a hand guess is a Hand, a dict (side, position[, user_id]) or (side, position)"
        try:
            if isinstance(hand, Hand):
                h = hand
            elif isinstance(hand, Mapping):
                h = Hand(hand["side"], tuple(hand["position"]), int(hand.get("user_id", 0)), str(hand.get("tracker_frame", "")))
            elif isinstance(hand, (tuple, list)) and len(hand) in (2, 3):
                h = Hand(hand[0], tuple(hand[1]), *(int(v) for v in hand[2:]))
            else:
                raise InputError(f"{what}; got {type(hand).__name__}")
            position = tuple(float(v) for v in h.position)
        except (KeyError, TypeError, ValueError, OverflowError) as e:
            raise InputError(f"{what}; got {repr(hand)[:120]} ({type(e).__name__}: {e})") from None
        if isinstance(h.side, str):
            _check_text("side", h.side)
        if not isinstance(h.side, str) or len(position) != 3:
            raise InputError(f"a hand guess needs a side (str) and a position of 3 numbers; got {repr(hand)[:120]}")
        return h


@dataclass
class HandResult:
    """The estimate for one hand (all in the camera frame). ``error`` is ``None`` on success;
    otherwise it says why this hand got no estimate and the other fields are ``None``."""

    side: str
    user_id: int = 0
    tracker_frame: str = ""
    center: Optional[np.ndarray] = None
    center_px: Optional[tuple] = None
    head: Optional[str] = None
    quaternion: Optional[tuple] = None  # (x, y, z, w), hand → camera
    rotation: Optional[np.ndarray] = None  # 3×3, columns = hand axes in the camera frame
    keypoints: Optional[np.ndarray] = None  # 3×3 rows: wrist, index root, pinkie root
    joints: Optional[np.ndarray] = None  # 25×3 rows in JOINT_NAMES order (the dense head only)
    joint_spread: Optional[np.ndarray] = None  # 25: the spread of each joint's votes (m)
    heads: dict = field(default_factory=dict)  # head name → (x, y, z, w)
    disagreement_deg: Optional[float] = None
    # the probability that ``rotation`` is within 30° of the truth, calibrated on held-out scenes
    # from the vote confidence and the depth check (docs/method.md, "The depth check")
    confidence: Optional[float] = None
    vote_confidence: Optional[float] = None  # the dense head's vote spread and the heads' agreement
    check_margin_mm: Optional[float] = None  # how much better the answer explains the depth than its twin turned over
    check_cost_mm: Optional[float] = None  # the depth check's cost of the answer: its mean unexplained depth
    error: Optional[str] = None
    detection_score: Optional[float] = None  # the detector's score, for hands it found

    @property
    def ok(self) -> bool:
        return self.error is None


def _result(raw: dict, hand: Hand, detection_score: Optional[float] = None) -> HandResult:
    if raw.get("error") is not None:
        return HandResult(side=raw["side"], user_id=hand.user_id, tracker_frame=hand.tracker_frame, error=raw["error"], detection_score=detection_score)
    return HandResult(
        side=raw["side"],
        user_id=hand.user_id,
        tracker_frame=hand.tracker_frame,
        center=np.asarray(raw["center"]),
        center_px=tuple(raw["center_px"]),
        head=raw["head"],
        quaternion=tuple(raw["quaternion"]),
        rotation=np.asarray(raw["rotation"]),
        keypoints=None if raw["keypoints"] is None else np.asarray(raw["keypoints"]),
        joints=None if raw["joints"] is None else np.asarray(raw["joints"]),
        joint_spread=None if raw["joint_spread"] is None else np.asarray(raw["joint_spread"]),
        heads={k: tuple(v) for k, v in raw["heads"].items()},
        disagreement_deg=raw["disagreement_deg"],
        confidence=raw["confidence"],
        vote_confidence=raw["vote_confidence"],
        check_margin_mm=raw["check_margin_mm"],
        check_cost_mm=raw["check_cost_mm"],
        detection_score=detection_score,
    )


@dataclass(frozen=True)
class Detection:
    """A hand the detector found: its side, score in (0, 1), centre pixel ``(u, v)``, centre
    ``position`` in the camera frame (metres) and ``track_id``, which stays the hand's while it
    stays in view from call to call (1–255; 0 where the call did not track)."""

    side: str
    score: float
    pixel: tuple
    position: tuple
    track_id: int


def _stamp(stamp: Any) -> Optional[float]:
    if stamp is None:
        return None
    if hasattr(stamp, "to_sec"):
        stamp = stamp.to_sec()
    try:
        value = float(stamp)
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(f"stamp must be seconds (a number or a rospy Time), not {stamp!r}: {e}") from None
    if not math.isfinite(value):
        raise InputError(f"stamp must be finite, not {value}")
    return value


def _detector_args(detector: Any) -> dict:
    if detector is None or isinstance(detector, bool):
        return {"detector": detector}
    if isinstance(detector, (str, os.PathLike)):
        _check_text("detector", str(detector))
        return {"detector": True, "detector_file": str(detector)}
    raise InputError(f"detector must be True, False, None or a path, not {type(detector).__name__}")


class Estimator:
    """The two-stage estimator (localization CNN, then pose CNNs), loaded once.

    ``head``: whose rotation is reported as ``quaternion`` / ``rotation``: one head
    (``"dense"``, ``"rot6d"``, ...) or heads joined by ``+`` for the rotation nearest the mean
    of theirs, each with an optional ``:weight`` (default :data:`DEFAULT_HEAD`, ``"dense"``;
    :data:`BLEND_HEAD`, ``"dense:16+rot6d"``, counts the dense head's rotation sixteen times
    beside the rot6d head's: a fraction of a degree more accurate on held-out data for twice
    the network work); ``extra_heads``: which heads run beside those (default ``"none"``; ``"all"``
    for the three holistic ones or e.g. ``"keypoint"``);
    ``models``: a model folder (default: the shipped models); ``threads``: libtorch threads
    (default: the cores available, at most 2; with several hands, each thread runs a group of them); ``views``: test-time in-plane
    views, 1 to 16 — each crop is also cut turned by 360°·j/views and the answers are
    averaged (the pose crop of networks trained on upright-turned boxes, the shipped ones, has
    two views: its box and the box turned by 180°), more accurate for up to ``views`` times the
    network work (docs/evaluation.md);
    ``refine``: whether the localization stage refines each hand position (default); ``False``
    centres the pose crop on the given positions, for callers whose positions are exact;
    ``second_view_above``: with one view and two published heads, a hand whose heads disagree by more than this many
    degrees also gets the second view, its pose crop turned by 180° (default
    :data:`DEFAULT_SECOND_VIEW_ABOVE`; ``None``: never);
    ``detector``: load the whole-frame hand detector, so that :meth:`estimate` without hands and
    :meth:`detect` find the hands themselves: ``True``, ``False``, or the path of its weights
    (default: where the model folder has a ``detector.ot``);
    ``min_confidence``: a hand the detector found whose ``confidence`` is below this (0 to 1) is
    not returned (default 0: every one is); a hand you give is always returned, with its
    confidence;
    ``camera_kind``: which frames go through the model folder's variants for a family of cameras,
    where it has them: ``"auto"`` (default) by the image size, the RealSense D400 sizes
    (848×480, 1280×720 and the smaller D400 modes) through the active-stereo variant
    (``pose_dense.stereo.ot``), the Azure Kinect, Femto and Kinect v2 depth modes (640×576,
    320×288, 512×512, 1024×1024, 512×424) through the time-of-flight one (``pose_dense.tof.ot``, where a folder has one: the shipped folder has not);
    ``"stereo"`` or ``"tof"`` every frame through that family's (a D400 run at 640×480; an
    Azure Kinect's depth registered to its colour camera); ``"other"`` none.
    Raises :class:`ModelError` if a model file is missing, corrupt or mismatched, and
    :class:`InputError` for a bad ``head``, ``extra_heads``, ``views``, ``second_view_above``,
    ``min_confidence`` or ``camera_kind``.
    """

    def __init__(self, head: Optional[str] = None, models: Optional[str] = None, extra_heads: Optional[str] = None, threads: Optional[int] = None, views: int = 1, refine: bool = True, second_view_above: Optional[float] = DEFAULT_SECOND_VIEW_ABOVE, detector: Any = None, camera_kind: str = "auto", min_confidence: float = 0.0):
        threads = _native.default_threads() if threads is None else _checked_int("threads", threads, 1, _native.max_threads())
        views = _checked_int("views", views, 1, 1 << 16)
        for name, text in (("head", head), ("extra_heads", extra_heads)):
            if text is not None and not isinstance(text, str):
                raise InputError(f"{name} must be a str or None, not {type(text).__name__}")
            _check_text(name, text)
        _check_text("models", models)
        if not isinstance(camera_kind, str):
            raise InputError(f"camera_kind must be a str, not {type(camera_kind).__name__}")
        _check_text("camera_kind", camera_kind)
        try:
            second = None if second_view_above is None else float(second_view_above)
        except (TypeError, ValueError, OverflowError) as e:
            raise InputError(f"second_view_above must be a number or None: {e}") from None
        try:
            least = float(min_confidence)
        except (TypeError, ValueError, OverflowError) as e:
            raise InputError(f"min_confidence must be a number: {e}") from None
        self._native = _native._Estimator(head=head, models=shipped_models() if models is None else str(models), extra_heads=extra_heads, threads=threads, views=views, refine=bool(refine), second_view_above=second, camera_kind=camera_kind, min_confidence=least, **_detector_args(detector))

    @property
    def second_view_above(self) -> Optional[float]:
        return self._native.second_view_above

    @property
    def views(self) -> int:
        return self._native.views

    @property
    def camera_kind(self) -> str:
        """Which frames go through a camera family's variants: ``"auto"``, ``"stereo"``, ``"tof"`` or ``"other"``."""
        return self._native.camera_kind

    @property
    def variant_heads(self) -> dict:
        """Per camera family (``"stereo"``, ``"tof"``), the heads the model folder has a variant of for it."""
        return dict(self._native.variant_heads)

    @property
    def refine(self) -> bool:
        return self._native.refine

    @property
    def head(self) -> str:
        return self._native.head

    @property
    def heads(self) -> list:
        return self._native.heads

    @property
    def has_detector(self) -> bool:
        return self._native.has_detector

    def detect(self, depth: np.ndarray, camera: Any, *, stamp: Any = None, track: bool = True) -> list:
        """Every hand the detector finds in one depth image, strongest first, as
        :class:`Detection`; the GIL is released meanwhile. ``stamp`` (seconds or a rospy Time;
        default: the time of the call) lets track ids follow the hands across calls, and a
        hand's side is its track's (the detector's votes over the frames). ``track=False``
        takes the image as a view of its own, as for the images of a dataset: each detection
        with its own side and ``track_id`` 0, the tracks of earlier calls left as they were
        (with tracking, unrelated images a moment apart would pass sides from one hand to
        another at the same place). The camera's distortion is undone first, as :meth:`estimate`
        undoes it. Raises :class:`Error` where no detector is loaded."""
        cam = Camera.of(camera)
        if not isinstance(depth, np.ndarray):
            raise InputError(f"depth must be a numpy array, not {type(depth).__name__}")
        if depth.ndim == 2:
            cam = cam.sized(depth.shape)
        found = self._native.detect(depth, cam._tuple(), _stamp(stamp), bool(track), cam._distortion())
        return [Detection(side, score, tuple(pixel), tuple(position), track) for side, score, pixel, position, track in found]

    def estimate(self, depth: np.ndarray, camera: Any, hands: Optional[Iterable[Any]] = None, *, stamp: Any = None, track: bool = True) -> list:
        """Estimates every hand of one depth image; the GIL is released meanwhile.

        Without ``hands``, the detector finds them (see :meth:`detect`; ``stamp`` and ``track``
        are its): each result's ``user_id`` is then its track id and ``detection_score`` the
        detector's score, and a hand whose estimated centre lies within
        :data:`DISTINCT_HANDS_M` of a stronger one's is that hand, returned once.

        ``depth``: 2-D ``uint16`` (millimetres, 0 = no reading) or ``float32`` (metres, NaN = no
        reading) of the camera's size; C-contiguous arrays are read in place, without a copy.
        ``camera``: see :meth:`Camera.of`. ``hands``: guesses, see :meth:`Hand.of`; the first
        :data:`MAX_HANDS` are estimated, each one beyond gets its own error, and more than
        4096 raise :class:`InputError`. Returns one :class:`HandResult` per guess, in order.
        """
        cam = Camera.of(camera)
        if hands is not None:
            # beyond MAX_HANDS a hand gets its own error; an endless iterable is refused
            try:
                hands = iter(hands)
            except TypeError:
                raise InputError(f"hands must be an iterable of hand guesses, not {type(hands).__name__}") from None
            guesses = [Hand.of(h) for h in itertools.islice(hands, _MAX_GUESSES + 1)]
            if len(guesses) > _MAX_GUESSES:
                raise InputError(f"more than {_MAX_GUESSES} hand guesses in one call")
        if not isinstance(depth, np.ndarray):
            raise InputError(f"depth must be a numpy array, not {type(depth).__name__}")
        if depth.ndim == 2:
            cam = cam.sized(depth.shape)
        distortion = cam._distortion()
        if hands is None:
            raw = self._native.estimate(depth, cam._tuple(), None, distortion, _stamp(stamp), bool(track))
            return [_result(r, Hand(r["side"], tuple(r["position"]), r["track_id"]), r["detection_score"]) for r in raw]
        raw = self._native.estimate(depth, cam._tuple(), [(h.side, tuple(float(v) for v in h.position)) for h in guesses], distortion)
        return [_result(r, guesses[r["given"]]) for r in raw]

    def estimate_ros(self, image: Any, info: Any, tf_buffer: Any = None, **tracker) -> list:
        """:meth:`estimate` from a ``sensor_msgs/Image``, its ``sensor_msgs/CameraInfo`` and a
        ``tf2_ros.Buffer`` holding the tracker's frames (keyword arguments go to
        :func:`hands_from_tf`); without a buffer, the detector finds the hands (the image's
        stamp keeps their track ids)."""
        depth = depth_from_image(image)
        if tf_buffer is None:
            return self.estimate(depth, camera_from_info(info), stamp=image.header.stamp)
        hands = hands_from_tf(tf_buffer, image.header.frame_id, image.header.stamp, **tracker)
        return self.estimate(depth, camera_from_info(info), hands)


def render_scene(seed: int = 0, *, noise: bool = True, sensor: Optional[str] = None):
    """One synthetic frame, made as the training data is: ``(depth, labels)`` with ``depth`` a
    float32 array (metres, NaN = no reading; 480×640 by default) and ``labels`` a dict (camera,
    side, center, center_px, quaternion (x, y, z, w), rotation, keypoints, joints (25×3),
    tracker_guess, pose_class). ``sensor``: one of :data:`SENSORS` (its resolution, intrinsics
    drawn around the nominal ones, noise, hand range, close views and held objects); ``None``,
    the Kinect v1 at 0.8–3.5 m."""
    depth, labels = _native.render_scene(int(seed), noise=noise, sensor=sensor)
    labels["camera"] = Camera(*labels["camera"])
    return depth, labels


def render_people(seed: int = 0, *, people: int = 2, sensor: Optional[str] = None, t: float = 0.0):
    """A frame of the simulator's people moving their hands (as the simulator node and the demo
    bags make them): ``(depth, labels)``, ``depth`` float32 metres (NaN = no reading) and
    ``labels`` a dict (camera, hands: one dict per hand with user, side, center, center_px,
    quaternion (x, y, z, w), tracker_guess). ``people`` 1 to 4; ``sensor`` one of
    :data:`SENSORS` (default ``kinect``); ``t`` the time in seconds."""
    depth, labels = _native.render_people(int(seed), people=int(people), sensor=sensor, t=float(t))
    labels["camera"] = Camera(*labels["camera"])
    return depth, labels


def depth_from_image(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/Image`` (16UC1 / mono16 in mm, or 32FC1 in m) as a 2-D numpy array —
    a view of the message's bytes where the row step allows, no copy."""
    encoding = msg.encoding
    if encoding in ("16UC1", "mono16"):
        dtype = np.dtype(">u2" if msg.is_bigendian else "<u2")
    elif encoding == "32FC1":
        dtype = np.dtype(">f4" if msg.is_bigendian else "<f4")
    else:
        raise InputError(f"unsupported depth encoding {encoding!r} (expected 16UC1 / mono16 in mm, or 32FC1 in m)")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    buf = msg.data if isinstance(msg.data, (bytes, bytearray, memoryview)) else bytes(msg.data)
    if step < w * dtype.itemsize or len(buf) < step * h:
        raise InputError(f"{encoding} image of {w}×{h} with step {step} needs {step * h} bytes, has {len(buf)}")
    rows = np.frombuffer(buf, dtype=np.uint8, count=step * h).reshape(h, step)[:, : w * dtype.itemsize]
    out = rows.view(dtype).reshape(h, w)
    native = np.uint16 if dtype.kind == "u" else np.float32
    return out.astype(native, copy=False) if dtype.byteorder in ("=", "|", "<") else out.astype(native)


def camera_from_info(msg: Any) -> Camera:
    """A ``sensor_msgs/CameraInfo`` as a :class:`Camera`: ``K``, the size, and the distortion
    (``distortion_model``, ``D``) that the estimate undoes as the node does; :class:`CameraError`
    if the camera is uncalibrated (all-zero ``K``)."""
    k = list(msg.K)
    if len(k) != 9 or k[0] <= 0 or k[4] <= 0:
        frame = getattr(getattr(msg, "header", None), "frame_id", "?")
        raise CameraError(f"camera_info of frame {frame!r} has no calibration (K = {k})")
    model = getattr(msg, "distortion_model", "") or ""
    d = tuple(itertools.islice(getattr(msg, "D", ()) or (), 65))
    return Camera(k[0], k[4], k[2], k[5], int(msg.width), int(msg.height), str(model), d)


def hands_from_tf(tf_buffer: Any, image_frame: str, stamp: Any, *,
                  pattern: str = "{side}_hand_{user}", users: Iterable[int] = range(1, 16),
                  tolerance: float = 0.1, timeout: float = 0.0) -> list:
    """The tracker's hands (openni_tracker's ``left_hand_<user>`` / ``right_hand_<user>``) as
    guesses in ``image_frame`` at ``stamp``, from a ``tf2_ros.Buffer``. A frame whose newest
    transform is more than ``tolerance`` seconds from ``stamp`` is left out (a user who is no
    longer tracked); within it the newest transform is used."""
    import rospy  # only needed here
    import tf2_ros

    out = []
    for user in users:
        for side in ("left", "right"):
            name = pattern.format(side=side, user=user)
            if not tf_buffer.can_transform(image_frame, name, rospy.Time(0)):
                continue
            try:
                t = tf_buffer.lookup_transform(image_frame, name, stamp, rospy.Duration(timeout))
            except tf2_ros.ExtrapolationException:
                t = tf_buffer.lookup_transform(image_frame, name, rospy.Time(0))
                if abs((t.header.stamp - stamp).to_sec()) > tolerance:
                    continue
            except (tf2_ros.LookupException, tf2_ros.ConnectivityException):
                continue
            p = t.transform.translation
            out.append(Hand(side, (p.x, p.y, p.z), user, name))
    return out
