"""The hand detector from Python: hands found without a tracker, their track ids, and the errors
of an estimator without a detector."""

import math
import shutil

import numpy as np
import pytest

import hand_orientation as ho


@pytest.fixture(scope="module")
def estimator():
    return ho.Estimator()


def test_the_shipped_models_have_a_detector_and_estimate_finds_the_hands(estimator):
    assert estimator.has_detector
    found = total = 0
    for seed in range(1_000_000, 1_000_012):
        depth, labels = ho.render_scene(seed, sensor="kinect")
        truth = np.asarray(labels["center"])
        if labels["center_px"] is None:
            continue
        total += 1
        results = estimator.estimate(depth, labels["camera"])
        near = [r for r in results if r.ok and np.linalg.norm(r.center - truth) < 0.06]
        if near:
            found += 1
            r = near[0]
            assert 0.0 < r.detection_score < 1.0
            assert r.user_id >= 1 and r.tracker_frame == ""
    # one-hand scenes of the pose networks (some seen edge-on or hidden by an occluder)
    assert found >= 0.6 * total, f"{found} of {total}"


def test_track_ids_follow_a_hand_from_call_to_call_and_stamps_are_checked(estimator):
    depth, labels = ho.render_scene(1_000_003, sensor="d435")
    first = estimator.detect(depth, labels["camera"], stamp=100.0)
    again = estimator.detect(depth, labels["camera"], stamp=100.033)
    assert first, "no hand found"
    assert {d.track_id for d in again} >= {first[0].track_id}
    assert all(isinstance(d, ho.Detection) and d.side in ("left", "right") for d in first)
    for bad in (math.nan, "soon", object()):
        with pytest.raises(ho.InputError):
            estimator.detect(depth, labels["camera"], stamp=bad)


def test_an_estimator_without_a_detector_says_what_is_missing(tmp_path, root):
    for name in ("localization", "pose_dense"):
        for ext in ("ot", "json"):
            shutil.copy(root / "models" / f"{name}.{ext}", tmp_path / f"{name}.{ext}")
    plain = ho.Estimator(models=str(tmp_path))
    assert not plain.has_detector
    depth, labels = ho.render_scene(1_000_001)
    with pytest.raises(ho.Error, match="detector"):
        plain.estimate(depth, labels["camera"])
    with pytest.raises(ho.ModelError):
        ho.Estimator(models=str(tmp_path), detector=True)
    # with hands given it works as before
    guess = ("left" if labels["side"] == "left" else "right", labels["tracker_guess"])
    assert plain.estimate(depth, labels["camera"], [guess])[0].ok
