"""Other depth cameras (the sensor profiles), the real SR305 frames, and inputs that must give
a typed error quickly: resource parameters, sizes, text, special files."""

import importlib.util
import os
import shutil
import time

import numpy as np
import pytest

import hand_orientation as ho
from hand_orientation import viz

# what each profile's ROS driver publishes by default: (width, height)
DRIVER_SIZES = {
    "kinect": (640, 480),
    "astra": (640, 480),
    "sr305": (640, 480),
    "d415": (1280, 720),
    "d435": (848, 480),
    "d455": (848, 480),
    "azure_nfov": (640, 576),
    "azure_wfov": (512, 512),
    "kinect_v2": (512, 424),
}


@pytest.fixture(scope="module")
def estimator():
    return ho.Estimator()


@pytest.fixture(scope="module")
def real_frames_script(root):
    spec = importlib.util.spec_from_file_location("real_frames", root / "scripts" / "real_frames.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_profile_renders_at_its_drivers_size_and_is_answered(estimator):
    assert sorted(ho.SENSORS) == sorted(DRIVER_SIZES)
    answered = 0
    for k, name in enumerate(ho.SENSORS):
        for seed in range(4):
            depth, labels = ho.render_scene(100 * k + seed, sensor=name)
            cam = labels["camera"]
            assert depth.shape == (DRIVER_SIZES[name][1], DRIVER_SIZES[name][0]) == (cam.height, cam.width)
            [hand] = estimator.estimate(depth, cam, [ho.Hand(labels["side"], labels["tracker_guess"])])
            answered += hand.ok
    # a hand the simulated tracker places beside the image or behind an object may get an
    # error; nearly all are answered
    assert answered >= 0.9 * 4 * len(DRIVER_SIZES)


def test_a_hand_whose_guess_lies_beyond_the_border_is_answered(estimator):
    # a hand at the image's edge: the simulated tracker's guess, a few centimetres off, may
    # project beyond the border; the search starts at the nearest image pixel
    answered = []
    for seed in range(3000):
        depth, labels = ho.render_scene(seed, sensor="kinect")
        cam, g = labels["camera"], labels["tracker_guess"]
        u, v = ho.project(g, fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy, width=cam.width, height=cam.height)
        if -0.5 <= u < cam.width - 0.5 and -0.5 <= v < cam.height - 0.5:
            continue
        [h] = estimator.estimate(depth, cam, [ho.Hand(labels["side"], g)])
        assert h.ok, (seed, h.error)
        # the hand found, not the border: within 4 cm of the truth across the ray
        tu, tv = labels["center_px"]
        assert np.hypot(h.center_px[0] - tu, h.center_px[1] - tv) < cam.fx * 0.04 / g[2], seed
        answered.append(seed)
        if len(answered) == 3:
            break
    assert len(answered) == 3
    # a guess beyond half the localization box (0.5 m) of the border: an error, as before
    depth, labels = ho.render_scene(answered[0], sensor="kinect")
    [far] = estimator.estimate(depth, labels["camera"], [ho.Hand("left", (2.0, 0.0, 1.0))])
    assert not far.ok and "outside" in far.error


def test_a_camera_without_a_size_takes_the_arrays(estimator):
    depth, labels = ho.render_scene(3, sensor="d435")
    cam = labels["camera"]
    hands = [ho.Hand(labels["side"], labels["tracker_guess"])]
    [sized] = estimator.estimate(depth, cam, hands)
    [unsized] = estimator.estimate(depth, dict(fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy), hands)
    assert sized.ok and sized.quaternion == unsized.quaternion
    # a size given is checked against the array's
    with pytest.raises(ho.InputError, match="shape"):
        estimator.estimate(depth, dict(fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy, width=640, height=480), hands)


def test_the_real_sr305_frames_are_read_and_their_hands_answered(estimator, real_frames_script):
    frames = real_frames_script.real_frames()
    assert len(frames) == 19
    labels = real_frames_script.labelled_pixels()
    assert sorted(labels) == sorted(name for name, _ in frames)
    on_surface = 0
    for name, depth in frames:
        assert depth.shape == (480, 640) and depth.dtype == np.float32
        cam = real_frames_script.REAL_CAMERA
        guess = real_frames_script.labelled_centre(depth, cam, labels[name])
        assert guess is not None and 0.3 < guess[2] < 0.8, name
        [hand] = estimator.estimate(depth, cam, [ho.Hand("right", guess)])
        assert hand.ok, (name, hand.error)
        residuals = real_frames_script.surface_residuals_mm(depth, cam, hand.joints)
        # the voted joints lie inside the hand: a few mm to 2 cm behind the measured skin
        on_surface += len(residuals) > 10 and -10.0 <= np.median(residuals) <= 40.0
    assert on_surface >= 17, on_surface


def test_the_real_frames_keypoint_labels_make_hand_frames_as_the_method_does(real_frames_script):
    """The hand-placed wrists and finger roots: one set per real frame, each point on the hand
    (measured depth near the hand's centre), and the script's hand frame is the method's: on
    synthetic scenes ho.hand_frame, which the script uses, gives exactly the labels' rotation
    from their keypoints."""
    rf = real_frames_script
    points, errors = rf.labelled_keypoints()
    frames = rf.real_frames()
    assert sorted(points) == sorted(name for name, _ in frames)
    assert errors == [8.0, 5.0, 5.0]
    centres = rf.labelled_pixels()
    for name, depth in frames:
        centre = rf.labelled_centre(depth, rf.REAL_CAMERA, centres[name])
        for uv in points[name]:
            p = rf.keypoint_point(depth, rf.REAL_CAMERA, uv)
            assert p is not None and abs(p[2] - centre[2]) < 0.08, (name, uv)
        frame = rf.labelled_frame(depth, rf.REAL_CAMERA, points[name], "right")
        assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-9) and np.linalg.det(frame) > 0
    for seed in range(4):
        _, labels = ho.render_scene(seed, sensor="sr305")
        w, i, p = np.asarray(labels["keypoints"])
        assert rf.angle_deg(np.asarray(ho.hand_frame(w, i, p, labels["side"])), np.asarray(labels["rotation"])) < 1e-6
    # no frame from points that coincide or lie on one line, or are not numbers
    for bad in (((0, 0, 1),) * 3, ((0, 0, 1), (0, 0.1, 1), (0, 0.2, 1)), ((0, 0, 1), (0.02, 0.1, 1), (np.nan, 0.1, 1))):
        with pytest.raises(ho.InputError):
            ho.hand_frame(*bad, "left")
    with pytest.raises(ho.InputError):
        ho.hand_frame((0, 0, 1), (0.02, 0.1, 1), (-0.02, 0.1, 1), "up")


def test_the_default_agrees_with_the_hand_placed_labels_of_the_real_frames(estimator, real_frames_script):
    """The default's rotation against the hand frames of the placed keypoints: within 25° on
    average (13.6° with the nets shipped today, the labels' own uncertainty about 10°; a net that
    fails on real depth, as on the close real views it was not made for, scores 40° and more)."""
    rf = real_frames_script
    points, _ = rf.labelled_keypoints()
    centres = rf.labelled_pixels()
    errors, as_left = [], []
    for name, depth in rf.real_frames():
        guess = rf.labelled_centre(depth, rf.REAL_CAMERA, centres[name])
        [hand] = estimator.estimate(depth, rf.REAL_CAMERA, [ho.Hand("right", guess)])
        errors.append(rf.angle_deg(rf.labelled_frame(depth, rf.REAL_CAMERA, points[name], "right"), hand.rotation))
        # the labels name the hand: the same points taken for a left hand's disagree
        as_left.append(rf.angle_deg(rf.labelled_frame(depth, rf.REAL_CAMERA, points[name], "left"), hand.rotation))
    assert np.mean(errors) < 25.0, errors
    assert np.mean(as_left) > np.mean(errors) + 20.0, (np.mean(as_left), np.mean(errors))


def test_the_shipped_detector_finds_the_labelled_hand_in_most_real_frames(root, real_frames_script):
    """The shipped detector, on the real SR305 frames it never saw: a detection within 10 cm of
    the hand centre placed by eye in at least half of them (17 of 19 with the detector shipped
    today; the nearest frames are missed)."""
    est = ho.Estimator(detector=str(root / "models/detector.ot"))
    figures, tiles = real_frames_script.detector_figures(est, real_frames_script.real_frames())
    assert figures["frames"] == 19 and len(tiles) == 19
    assert figures["hand_found"] >= 10, figures
    assert figures["side_right"] >= figures["hand_found"] // 2, figures


def test_the_label_free_checks_are_zero_for_an_exactly_equivariant_answer(real_frames_script):
    """The turn and mirror maps of the script are the camera's: a point and its pixel move
    together (so a perfect estimator scores 0° on both checks)."""
    _, depth = real_frames_script.real_frames()[0]
    cam = real_frames_script.REAL_CAMERA
    p = np.array([0.05, -0.03, 0.5])
    u = (cam.fx * p[0] / p[2] + cam.cx, cam.fy * p[1] / p[2] + cam.cy)
    for k in (1, 2, 3):
        d, c, t = real_frames_script.turned(depth, cam, k)
        q = t @ p
        uq = (c.fx * q[0] / q[2] + c.cx, c.fy * q[1] / q[2] + c.cy)
        back = np.rot90(np.arange(depth.size).reshape(depth.shape), k)
        # the pixel the turned point lands on holds the original pixel the point was on
        assert back[int(round(uq[1])), int(round(uq[0]))] == int(round(u[1])) * depth.shape[1] + int(round(u[0]))
    d, c = real_frames_script.mirrored(depth, cam)
    q = real_frames_script.S @ p
    assert abs((c.fx * q[0] / q[2] + c.cx) - ((depth.shape[1] - 1) - u[0])) < 1e-9


def test_read_depth_png_refuses_what_is_not_a_16_bit_greyscale_file(tmp_path):
    rgb = tmp_path / "rgb.png"
    viz.save_png(str(rgb), np.zeros((4, 4, 3), dtype=np.uint8))
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)
    for bad, match in ((rgb, "16-bit greyscale"), ("/dev/zero", "not a regular file"),
                       (fifo, "not a regular file"), (tmp_path, "not a regular file"),
                       (tmp_path / "missing.png", "No such file")):
        t = time.monotonic()
        with pytest.raises(ho.InputError, match=match):
            ho.read_depth_png(str(bad))
        assert time.monotonic() - t < 1.0


@pytest.mark.parametrize("kwargs", [dict(threads=10**6), dict(threads=2**40), dict(threads=0),
                                    dict(threads=1.5), dict(views=-1), dict(views=2**64),
                                    dict(head="\ud800"), dict(second_view_above="x")])
def test_resource_parameters_beyond_their_bounds_are_input_errors_at_once(kwargs):
    t = time.monotonic()
    with pytest.raises(ho.InputError):
        ho.Estimator(**kwargs)
    assert time.monotonic() - t < 1.0


def test_sizes_text_and_depths_no_camera_has_are_typed_errors(estimator):
    depth, labels = ho.render_scene(5)
    hands = [ho.Hand(labels["side"], labels["tracker_guess"])]
    for width in (640.7, 2**64, -640, True):
        with pytest.raises(ho.CameraError):
            estimator.estimate(depth, ho.Camera(570.0, 570.0, 319.5, 239.5, width, 480), hands)
    assert ho.Camera.of(dict(fx=570, fy=570, cx=319.5, cy=239.5, width=640.0, height=480)).width == 640
    with pytest.raises(ho.InputError):
        estimator.estimate(depth, labels["camera"], [("\ud800", labels["tracker_guess"])])
    # depth beyond 100 m is no measurement: a frame of 3.4e38 m is a frame without depth
    far = np.full_like(depth, 3.4e38)
    [hand] = estimator.estimate(far, labels["camera"], [ho.Hand(labels["side"], (0.0, 0.0, 3e38))])
    assert not hand.ok
    [hand] = estimator.estimate(depth, labels["camera"], hands)
    assert hand.ok


def test_model_files_that_are_links_to_devices_or_fifos_are_refused_at_once(root, tmp_path):
    for f in (root / "models").glob("*.ot"):
        shutil.copy(f, tmp_path / f.name)
        shutil.copy(f.with_suffix(".json"), tmp_path / f.with_suffix(".json").name)
    meta = tmp_path / "localization.json"
    for make in (lambda: meta.symlink_to("/dev/zero"), lambda: meta.symlink_to("/dev/urandom"),
                 lambda: os.mkfifo(meta)):
        meta.unlink()
        make()
        t = time.monotonic()
        with pytest.raises(ho.ModelError, match="not a regular file"):
            ho.Estimator(models=tmp_path)
        assert time.monotonic() - t < 1.0


def test_each_cameras_frames_go_through_its_familys_variant_by_their_size(root, tmp_path):
    # a folder with both families' variants, each a network of its own: the shipped stereo
    # variant serves as the time-of-flight one too, so that each answer tells its net apart
    for name in ("localization", "pose_dense", "pose_dense.stereo"):
        for ext in (".ot", ".json"):
            shutil.copy(root / "models" / (name + ext), tmp_path / (name + ext))
    plain = tmp_path / "one"
    plain.mkdir()
    for name in ("localization", "pose_dense"):
        for ext in (".ot", ".json"):
            shutil.copy(root / "models" / (name + ext), plain / (name + ext))
    assert ho.Estimator(models=plain, detector=False).variant_heads == {"stereo": [], "tof": []}
    assert ho.Estimator(models=tmp_path, detector=False).variant_heads == {"stereo": ["dense"], "tof": []}
    for ext in (".ot", ".json"):
        shutil.copy(root / "models" / ("pose_dense.stereo" + ext), tmp_path / ("pose_dense.tof" + ext))
    kinds = ("auto", "stereo", "tof", "other")
    est = {k: ho.Estimator(models=tmp_path, detector=False, camera_kind=k) for k in kinds}
    assert est["auto"].variant_heads == {"stereo": ["dense"], "tof": ["dense"]}
    assert est["auto"].camera_kind == "auto" and est["tof"].camera_kind == "tof"
    for sensor, family in (("d435", "stereo"), ("d415", "stereo"), ("kinect", "other"),
                           ("azure_nfov", "tof"), ("kinect_v2", "tof"), ("astra", "other")):
        depth, labels = ho.render_scene(7, sensor=sensor)
        hands = [ho.Hand(labels["side"], labels["tracker_guess"])]
        got = {k: e.estimate(depth, labels["camera"], hands)[0] for k, e in est.items()}
        assert all(g.ok for g in got.values())
        assert np.allclose(got["auto"].quaternion, got[family].quaternion, atol=1e-6), sensor
        assert not np.allclose(got["auto"].quaternion, got["other" if family != "other" else "tof"].quaternion, atol=1e-4), sensor
    with pytest.raises(ho.InputError, match="camera kind"):
        ho.Estimator(camera_kind="realsense")
