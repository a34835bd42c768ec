"""The Python API: estimates, dtypes, errors, the rospy helpers, and agreement with the CLI."""

import json
import math
import shutil
import subprocess
import time

import numpy as np
import pytest

import hand_orientation as ho


@pytest.fixture(scope="module")
def estimator():
    return ho.Estimator()


@pytest.fixture(scope="module")
def scene():
    return ho.render_scene(seed=5)


def guess(labels):
    return ho.Hand(labels["side"], labels["tracker_guess"])


def quaternion_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_estimates_a_rendered_hand_with_no_arguments(estimator, scene):
    depth, labels = scene
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    # the default: the dense head alone, nothing beside it
    assert estimator.head == ho.DEFAULT_HEAD == "dense"
    assert estimator.heads == ["dense"]
    [alone] = estimator.estimate(depth, labels["camera"], [guess(labels)])
    assert alone.ok and alone.side == labels["side"] and set(alone.heads) == {"dense"}
    assert np.allclose(alone.rotation, quaternion_matrix(alone.heads["dense"]), atol=1e-9)
    # the blend: the two heads whose rotations are averaged, the dense one weighted 16 times
    blend = ho.Estimator(head=ho.BLEND_HEAD)
    assert ho.BLEND_HEAD == "dense:16+rot6d" and set(blend.heads) == {"dense", "rot6d"}
    [h] = blend.estimate(depth, labels["camera"], [guess(labels)])
    assert h.ok and h.side == labels["side"]
    q = np.array(h.quaternion)
    assert abs(np.linalg.norm(q) - 1) < 1e-9
    r = h.rotation
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-9)
    # the quaternion (x, y, z, w) and the matrix are the same rotation
    assert np.allclose(quaternion_matrix(q), r, atol=1e-9)
    assert set(h.heads) == {"rot6d", "dense"}
    # what is published: the rotation nearest 16 × the dense head's matrix + the rot6d head's,
    # on the geodesic between the two and nearer the dense one
    dense, rot6d = (quaternion_matrix(h.heads[name]) for name in ("dense", "rot6d"))
    # the same dense head with or without rot6d, where rot6d buys it no second view
    [one_view] = ho.Estimator(head=ho.BLEND_HEAD, second_view_above=None).estimate(depth, labels["camera"], [guess(labels)])
    assert np.allclose(quaternion_matrix(one_view.heads["dense"]), alone.rotation, atol=1e-6)
    u, _, vt = np.linalg.svd(16.0 * dense + rot6d)
    assert np.allclose(u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt, r, atol=1e-9)
    apart = ho.geodesic_deg(dense, rot6d)
    assert apart > 0.1, "the heads agree: the weighting goes untested"
    assert abs(ho.geodesic_deg(r, dense) + ho.geodesic_deg(r, rot6d) - apart) < 1e-6
    assert ho.geodesic_deg(r, dense) < ho.geodesic_deg(r, rot6d)
    # heads joined by + without weights: their plain mean, halfway between them
    [even] = ho.Estimator(head="dense+rot6d").estimate(depth, labels["camera"], [guess(labels)])
    for m in (dense, rot6d):
        assert abs(ho.geodesic_deg(even.rotation, m) - apart / 2) < 1e-6
    assert h.keypoints.shape == (3, 3)
    assert h.joints.shape == (25, 3) and h.joint_spread.shape == (25,)
    [holistic] = ho.Estimator(head="rot6d", extra_heads="rot6d").estimate(depth, labels["camera"], [guess(labels)])
    assert holistic.joints is None and holistic.joint_spread is None, "joints come from the dense head only"
    assert 0.0 <= h.confidence <= 1.0
    # the refined centre is nearer the true centre than a 15 cm miss
    assert np.linalg.norm(h.center - np.array(labels["center"])) < 0.15


def test_the_dense_head_gives_every_joint_near_the_rendered_ones(root):
    assert len(ho.JOINT_NAMES) == 25 and ho.JOINT_NAMES[0] == "wrist"
    assert ho.JOINT_PARENTS[0] == -1 and all(0 <= p < j for j, p in enumerate(ho.JOINT_PARENTS) if j)
    # the palm the dense head's fit aligns: the wrist, then each long finger's first two joints,
    # as many as the shipped net's palm fit weights
    palm = [ho.JOINT_NAMES[k] for k in ho.PALM_JOINTS]
    fingers = ("index-finger", "middle-finger", "ring-finger", "pinky-finger")
    assert palm == ["wrist"] + [f"{f}-{j}" for f in fingers for j in ("metacarpal", "phalanx-proximal")]
    meta = json.loads((root / "models" / "pose_dense.json").read_text())
    assert len(meta["palm_fit_weights"]) == len(ho.PALM_JOINTS)
    dense = ho.Estimator(extra_heads="rot6d,dense")
    errors = []
    for seed in range(5, 15):
        depth, labels = ho.render_scene(seed=seed)
        truth = np.asarray(labels["joints"])
        assert truth.shape == (25, 3)
        [h] = dense.estimate(depth, labels["camera"], [guess(labels)])
        if not h.ok:  # a hand the tracker guessed off the image
            assert h.joints is None and "outside" in h.error
            continue
        assert h.joints.shape == (25, 3) and h.joint_spread.shape == (25,)
        assert np.all(h.joint_spread >= 0) and np.all(h.joint_spread < 0.2)
        errors.append(np.linalg.norm(h.joints - truth, axis=1).mean())
    # about 3 cm; joints voted at random would be off by the hand's size (about 10 cm)
    assert len(errors) >= 8 and np.mean(errors) < 0.045, errors


def test_in_plane_views_give_a_nearby_answer_and_bad_counts_are_refused(estimator, scene):
    depth, labels = scene
    four = ho.Estimator(extra_heads="rot6d", views=4)
    assert four.views == 4 and estimator.views == 1
    [a] = estimator.estimate(depth, labels["camera"], [guess(labels)])
    [b] = four.estimate(depth, labels["camera"], [guess(labels)])
    assert b.ok and np.allclose(b.rotation.T @ b.rotation, np.eye(3), atol=1e-9)
    # an average of four turned crops: not the one crop's answer, but near it
    angle = ho.geodesic_deg(a.rotation.tolist(), b.rotation.tolist())
    assert 1e-4 < angle < 60, angle
    assert 0 < np.linalg.norm(a.center - b.center) < 0.05
    for bad in (0, 17):
        with pytest.raises(ho.InputError, match="views"):
            ho.Estimator(extra_heads="rot6d", views=bad)


def test_the_second_view_goes_to_hands_whose_heads_disagree(scene):
    depth, labels = scene
    default = ho.Estimator()
    assert default.second_view_above == ho.DEFAULT_SECOND_VIEW_ABOVE == 30.0
    # the blend's two heads decide it (without the localization stage, which views=2 turns too)
    never, always, two = (ho.Estimator(head=ho.BLEND_HEAD, second_view_above=s, views=v, refine=False) for s, v in ((None, 1), (0, 1), (30, 2)))
    default = ho.Estimator(head=ho.BLEND_HEAD, refine=False)
    assert never.second_view_above is None
    run = lambda e: e.estimate(depth, labels["camera"], [guess(labels)])[0]
    a, b, c, d = run(never), run(always), run(two), run(default)
    # one head cannot disagree with itself: the default never cuts a second view
    alone, alone_always = (run(ho.Estimator(second_view_above=s, refine=False)) for s in (None, 0))
    assert np.array_equal(alone.rotation, alone_always.rotation)
    # at 0 degrees every hand gets the second view: the pose stage's answer of two views (its
    # turned crop in a batch of its own, not beside the first: oneDNN's kernels by batch size
    # move an answer by up to about 1e-5 rad, so within 1e-4 rad)
    assert ho.geodesic_deg(b.rotation.tolist(), c.rotation.tolist()) < math.degrees(1e-4)
    assert ho.geodesic_deg(a.rotation.tolist(), b.rotation.tolist()) > 1e-4
    # the default: the one or the other, by the heads' disagreement with one view
    expected = b if a.disagreement_deg > 30.0 else a
    # the same computation (geodesic_deg's arccos reads about 2e-6° for equal matrices)
    assert ho.geodesic_deg(d.rotation.tolist(), expected.rotation.tolist()) < 1e-4
    for bad in (-1.0, 181.0, float("nan")):
        with pytest.raises(ho.InputError, match="second view"):
            ho.Estimator(second_view_above=bad)


def test_without_refinement_the_given_positions_are_the_centres(scene):
    depth, labels = scene
    exact = ho.Estimator(refine=False)
    assert exact.refine is False
    [hand] = exact.estimate(depth, labels["camera"], [ho.Hand(labels["side"], labels["center"])])
    u, v = labels["center_px"]
    assert hand.error is None and abs(hand.center_px[0] - u) < 1e-6 and abs(hand.center_px[1] - v) < 1e-6, (hand.center_px, u, v)
    assert ho.Estimator().refine


def test_uint16_millimetres_and_float32_metres_agree(estimator, scene):
    depth, labels = scene
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    metres = np.where(mm == 0, np.nan, mm / 1000.0).astype(np.float32)
    [a] = estimator.estimate(mm, labels["camera"], [guess(labels)])
    [b] = estimator.estimate(metres, labels["camera"], [guess(labels)])
    assert np.allclose(a.quaternion, b.quaternion, atol=1e-6) and np.allclose(a.center, b.center, atol=1e-6)
    # a non-contiguous view is accepted (copied once) and gives the same answer
    wide = np.zeros((480, 1280), dtype=np.uint16)
    wide[:, ::2] = mm
    [c] = estimator.estimate(wide[:, ::2], labels["camera"], [guess(labels)])
    assert np.allclose(a.quaternion, c.quaternion, atol=1e-9)


def test_cameras_as_objects_dicts_and_camera_info(estimator, scene):
    depth, labels = scene
    cam = labels["camera"]

    class Info:
        K = [cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1]
        width, height = cam.width, cam.height

    as_dict = dict(fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy, width=cam.width, height=cam.height)
    results = [estimator.estimate(depth, c, [guess(labels)])[0].quaternion for c in (cam, as_dict, Info())]
    assert results[0] == results[1] == results[2]


def test_hands_as_dicts_and_tuples_and_a_bad_hand_gets_its_own_error(estimator, scene):
    depth, labels = scene
    good = {"side": labels["side"], "position": labels["tracker_guess"], "user_id": 3}
    behind = ("left", (0.0, 0.0, -1.0))
    out = estimator.estimate(depth, labels["camera"], [good, behind, (labels["side"], labels["tracker_guess"])])
    assert out[0].ok and out[0].user_id == 3 and out[2].ok
    assert not out[1].ok and "behind the camera" in out[1].error and out[1].quaternion is None


@pytest.mark.parametrize(
    "hands, match",
    [
        (3, "iterable"),
        ([{"side": "left"}], "KeyError"),
        ([(None, (0.0, 0.0, 1.0))], "side"),
        ([("left", (0.0, 1.0))], "3 numbers"),
        ([("left", ("a", 0.0, 1.0))], "ValueError"),
        (iter(lambda: ("left", (0.0, 0.0, 1.0)), None), "more than 4096"),
    ],
)
def test_malformed_hand_guesses_raise_input_error(estimator, scene, hands, match):
    depth, labels = scene
    with pytest.raises(ho.InputError, match=match):
        estimator.estimate(depth, labels["camera"], hands)


def test_beyond_max_hands_each_extra_hand_gets_its_own_error(estimator, scene):
    depth, labels = scene
    out = estimator.estimate(depth, labels["camera"], [guess(labels)] * (ho.MAX_HANDS + 2))
    assert len(out) == ho.MAX_HANDS + 2
    assert all(r.ok for r in out[: ho.MAX_HANDS])
    assert all("more than 64 hands" in r.error for r in out[ho.MAX_HANDS:])


@pytest.mark.parametrize("camera", [{"fx": "x", "fy": 1, "cx": 1, "cy": 1}, (1.0, 2.0, "c", 4.0), (1, 1, 1, 1, float("inf"), 480)])
def test_cameras_of_other_things_than_numbers_raise_camera_error(estimator, scene, camera):
    depth, _ = scene
    with pytest.raises(ho.CameraError):
        estimator.estimate(depth, camera, [])


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.zeros((480, 640), dtype=np.float64), "dtype float64"),
        (np.zeros((480, 640, 1), dtype=np.uint16), "ndim 3"),
        (np.zeros((240, 320), dtype=np.uint16), r"shape \[240, 320\]"),
        ([[0] * 640] * 480, "numpy array"),
    ],
)
def test_wrong_depth_arrays_raise_input_error(estimator, scene, bad, match):
    _, labels = scene
    with pytest.raises(ho.InputError, match=match):
        estimator.estimate(bad, labels["camera"], [guess(labels)])


def test_bad_intrinsics_and_sides_raise_clear_errors(estimator, scene):
    depth, labels = scene
    with pytest.raises(ho.CameraError):
        estimator.estimate(depth, dict(fx=0.0, fy=570.0, cx=319.5, cy=239.5), [guess(labels)])
    with pytest.raises(ho.CameraError, match="lacks 'cy'"):
        estimator.estimate(depth, dict(fx=570.0, fy=570.0, cx=319.5), [guess(labels)])
    # focal lengths no depth camera has: refused at once (they once asked for a window of
    # hundreds of GB around the hand), and the estimator answers the next good frame
    for fx in (1e7, 1e5, 1e-3):
        t = time.monotonic()
        with pytest.raises(ho.CameraError, match="field of view"):
            estimator.estimate(depth, dict(fx=fx, fy=fx, cx=319.5, cy=239.5), [guess(labels)])
        assert time.monotonic() - t < 1.0
    [hand] = estimator.estimate(depth, labels["camera"], [guess(labels)])
    assert hand.error is None
    with pytest.raises(ho.InputError, match="left.*right"):
        estimator.estimate(depth, labels["camera"], [("middle", labels["tracker_guess"])])
    assert issubclass(ho.InputError, ho.Error) and issubclass(ho.ModelError, ho.Error) and issubclass(ho.CameraError, ho.Error)


def test_missing_and_corrupt_models_raise_model_error_naming_the_file(root, tmp_path):
    with pytest.raises(ho.ModelError, match="localization"):
        ho.Estimator(models=tmp_path)
    for f in (root / "models").glob("*.ot"):
        shutil.copy(f, tmp_path / f.name)
        shutil.copy(f.with_suffix(".json"), tmp_path / f.with_suffix(".json").name)
    (tmp_path / "pose_dense.ot").write_bytes(b"not a model")
    with pytest.raises(ho.ModelError, match="pose_dense.ot"):
        ho.Estimator(models=tmp_path)
    with pytest.raises(ho.InputError, match="unknown head"):
        ho.Estimator(head="euler")


def test_metrics_match_their_definitions():
    a = np.eye(3)
    c, s = np.cos(0.3), np.sin(0.3)
    b = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    # about z: x and y turn by 0.3 rad, z stays
    assert ho.orientation_error_deg(a.tolist(), b.tolist()) == pytest.approx(np.degrees(0.2), abs=1e-9)
    assert ho.geodesic_deg(a.tolist(), b.tolist()) == pytest.approx(np.degrees(0.3), abs=1e-6)
    assert ho.localization_error((10.0, 20.0), (13.0, 16.0)) == 3.5
    with pytest.raises(ho.InputError):
        ho.orientation_error_deg([[1, 0, 0], [0, 1, 0], [0, 0, 2]], a.tolist())


def test_render_scene_is_deterministic_in_its_seed():
    a, la = ho.render_scene(seed=11)
    b, lb = ho.render_scene(seed=11)
    c, _ = ho.render_scene(seed=12)
    assert np.array_equal(a, b, equal_nan=True) and la == lb
    assert not np.array_equal(a, c, equal_nan=True)
    clean, _ = ho.render_scene(seed=11, noise=False)
    assert np.isfinite(clean).sum() > np.isfinite(a).sum()


def test_depth_from_image_is_a_view_of_the_message_bytes():
    class Msg:
        encoding, is_bigendian, height, width, step = "16UC1", 0, 2, 3, 8  # 2 padding bytes per row
        data = np.array([[1, 2, 3, 0], [4, 5, 6, 0]], dtype="<u2").tobytes()

    d = ho.depth_from_image(Msg())
    assert d.tolist() == [[1, 2, 3], [4, 5, 6]] and d.dtype == np.uint16
    assert np.shares_memory(d, np.frombuffer(Msg.data, dtype=np.uint8))
    Msg.encoding = "rgb8"
    with pytest.raises(ho.InputError, match="rgb8"):
        ho.depth_from_image(Msg())
    Msg.encoding, Msg.is_bigendian = "16UC1", 1
    assert ho.depth_from_image(Msg())[0, 0] == 256  # 0x0001 read big-endian


def _bag(root, tmp_path, demo_bag, sensor):
    """The demo bag (Kinect), or one second of the simulator seen by ``sensor``, as its driver
    publishes it (the Azure Kinect's raw depth with rational_polynomial distortion)."""
    if sensor == "kinect":
        return demo_bag
    bag = tmp_path / f"{sensor}.bag"
    subprocess.run([str(root / "target/release/hand_orientation"), "sim-bag", "--out", str(bag), "--sensor", sensor,
                    "--seconds", "1", "--rate", "10"], check=True, capture_output=True)
    return bag


@pytest.mark.parametrize("sensor", ["kinect", "d435", "azure_nfov"])
def test_python_and_the_replay_give_one_answer_on_each_cameras_bag(root, demo_bag, estimator, tmp_path, sensor):
    """The same frames and guesses through Python (``estimate`` from the bag's messages, with
    the camera_info's distortion) and through `hand_orientation replay` (the node's path): the
    same hands to 1e-5 in the quaternion and 0.01 mm in the centre."""
    import rosbag

    bag_path = _bag(root, tmp_path, demo_bag, sensor)
    out = tmp_path / "replay.json"
    subprocess.run([str(root / "target/release/hand_orientation"), "replay", str(bag_path), "--quiet", "--json", str(out)], check=True)
    replay = json.loads(out.read_text())
    frames = {f["stamp_ns"]: f for f in replay["per_frame"]}
    info = None
    compared = distorted = 0
    with rosbag.Bag(str(bag_path)) as bag:
        types = bag.get_type_and_topic_info().topics
        image_topic = next(t for t, v in sorted(types.items()) if v.msg_type == "sensor_msgs/Image")
        info_topic = next(t for t, v in types.items() if v.msg_type == "sensor_msgs/CameraInfo")
        for topic, msg, _ in bag.read_messages(topics=[info_topic, image_topic]):
            if topic == info_topic:
                info = msg
                continue
            if msg.header.stamp.to_nsec() not in frames:
                continue  # a frame the replay dropped (its camera_info came after it)
            frame = frames[msg.header.stamp.to_nsec()]
            cam = ho.camera_from_info(info)
            distorted += any(cam.D)
            hands = [ho.Hand(h["side"], h["tracker_position"]) for h in frame["hands"]]
            results = estimator.estimate(ho.depth_from_image(msg), cam, hands)
            for r, h in zip(results, frame["hands"]):
                q, p = np.array(r.quaternion), np.array(h["orientation_xyzw"])
                assert min(np.abs(q - p).max(), np.abs(q + p).max()) < 1e-5
                assert np.abs(r.center - np.array(h["center"])).max() < 1e-5
                compared += 1
    assert compared == replay["hands"] >= (200 if sensor == "kinect" else 10)
    assert (distorted > 0) == (sensor == "azure_nfov")


def test_a_distorted_frame_is_undistorted_before_the_networks_see_it(estimator):
    """A camera_info's distortion is undone, as the node does: the answer differs from the one
    that ignores it, and zero coefficients are no distortion."""
    depth, labels = ho.render_scene(seed=11, sensor="azure_nfov")
    pinhole = labels["camera"]
    hand = [ho.Hand(labels["side"], labels["tracker_guess"])]
    d = (0.54, -0.06, 0.0001, -0.0001, -0.003, 0.88, 0.08, -0.02)
    lens = ho.Camera(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, pinhole.width, pinhole.height, "rational_polynomial", d)
    [plain] = estimator.estimate(depth, pinhole, hand)
    [undone] = estimator.estimate(depth, lens, hand)
    [zero] = estimator.estimate(depth, ho.Camera(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, pinhole.width, pinhole.height, "plumb_bob", (0.0,) * 5), hand)
    assert plain.ok and undone.ok
    assert np.abs(np.array(plain.quaternion) - np.array(zero.quaternion)).max() == 0
    assert np.abs(plain.center - undone.center).max() > 1e-4
    as_dict = dict(fx=pinhole.fx, fy=pinhole.fy, cx=pinhole.cx, cy=pinhole.cy, distortion_model="rational_polynomial", D=d)
    [from_dict] = estimator.estimate(depth, as_dict, hand)
    assert np.abs(from_dict.center - undone.center).max() == 0
    with pytest.raises(ho.CameraError, match="equidistant"):
        estimator.estimate(depth, ho.Camera(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, None, None, "equidistant", (0.1,)), hand)
    with pytest.raises(ho.CameraError, match="not numbers"):
        estimator.estimate(depth, ho.Camera(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, None, None, "plumb_bob", ("x",)), hand)


def test_detect_undoes_the_distortion_as_estimate_does(estimator):
    """The detector's hands of a distorted frame are those `estimate` starts from on it (one
    frame path for both), and not those of the frame taken as pinhole."""
    depth, labels = ho.render_people(seed=5, people=2, sensor="azure_nfov")
    pinhole = labels["camera"]
    d = (0.54, -0.06, 0.0001, -0.0001, -0.003, 0.88, 0.08, -0.02)
    lens = ho.Camera(pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy, pinhole.width, pinhole.height, "rational_polynomial", d)
    found = estimator.detect(depth, lens, track=False)
    plain = estimator.detect(depth, pinhole, track=False)
    assert found and plain
    estimated = {tuple(np.round(r["position"], 9)) for r in estimator._native.estimate(depth, lens._tuple(), None, lens._distortion(), None, False)}
    assert estimated and estimated <= {tuple(np.round(f.position, 9)) for f in found}
    assert [f.position for f in found] != [f.position for f in plain]


def test_the_gil_is_released_while_estimating(estimator, scene):
    """Another Python thread keeps running during a long estimate (it could not if the native
    call held the GIL: its longest pause would be the whole call). On a busy machine the
    scheduler alone can pause the spinning thread for tens of ms, so the call is long (about
    0.3 s) and the check gets three tries; a held GIL fails every one."""
    import threading

    depth, labels = scene
    hands = [guess(labels)] * 192
    seen = []
    for _ in range(3):
        done, call = threading.Event(), []

        def work():
            start = time.perf_counter()
            estimator.estimate(depth, labels["camera"], hands)
            call.append(time.perf_counter() - start)
            done.set()

        worker = threading.Thread(target=work)
        ticks = []
        worker.start()
        while not done.is_set():
            ticks.append(time.perf_counter())
        worker.join()
        longest_pause = max(b - a for a, b in zip(ticks, ticks[1:]))
        seen.append(f"{longest_pause * 1e3:.0f} ms of a {call[0] * 1e3:.0f} ms call")
        if longest_pause < 0.5 * call[0]:
            return
    pytest.fail("the main thread paused for most of each call: " + ", ".join(seen))
