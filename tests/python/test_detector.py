"""The hand detector from Python: hands found without a tracker, their track ids, and the errors
of an estimator without a detector."""

import math
import shutil

import numpy as np
import pytest

import hand_orientation as ho


# the hand detector the tests run
DETECTOR = "models/detector.ot"


@pytest.fixture(scope="module")
def estimator(root):
    return ho.Estimator(detector=str(root / DETECTOR))


def test_estimate_without_hands_finds_the_simulated_peoples_hands(estimator):
    assert estimator.has_detector
    found = total = 0
    for seed in range(1_000_000, 1_000_006):
        depth, labels = ho.render_people(seed, people=2, t=1.0)
        results = [r for r in estimator.estimate(depth, labels["camera"]) if r.ok]
        for r in results:
            assert 0.0 < r.detection_score < 1.0
            assert r.user_id >= 1 and r.tracker_frame == ""
        for hand in labels["hands"]:
            truth = np.asarray(hand["center"])
            if hand["center_px"] is None:
                continue
            total += 1
            found += any(np.linalg.norm(r.center - truth) < 0.06 for r in results)
    # two people at 1.8-2.7 m; a few hands hidden behind the other hand or the body
    assert found >= 0.6 * total, f"{found} of {total}"


def test_track_ids_follow_a_hand_from_call_to_call_and_stamps_are_checked(estimator):
    depth, labels = ho.render_people(1_000_003, people=1, sensor="d435")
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
    with pytest.raises(ho.InputError):
        ho.Estimator(models=str(tmp_path), detector=3)
    assert ho.Estimator(models=str(tmp_path), detector=str(root / DETECTOR)).has_detector
    assert not plain.has_detector
    depth, labels = ho.render_scene(1_000_001)
    with pytest.raises(ho.Error, match="detector"):
        plain.estimate(depth, labels["camera"])
    with pytest.raises(ho.ModelError):
        ho.Estimator(models=str(tmp_path), detector=True)
    # with hands given it works as before
    guess = ("left" if labels["side"] == "left" else "right", labels["tracker_guess"])
    assert plain.estimate(depth, labels["camera"], [guess])[0].ok
