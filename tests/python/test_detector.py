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


def test_a_hand_is_published_once_however_many_detections_the_pose_stage_put_on_it(estimator):
    from hand_orientation import _native

    r = ho.DISTINCT_HANDS_M
    assert 0.0 <= r <= 0.1
    # the strongest first: a second centre nearer than the radius to a kept one is that hand
    near, far = (0.0, 0.0, 1.0), (0.5, 0.0, 1.0)
    beside = (r / 2, 0.0, 1.0)
    assert _native.distinct_hands([near, beside, None, far]) == [True, r == 0.0, True, True]
    with pytest.raises(ho.InputError):
        _native.distinct_hands([None] * 5000)
    # what estimate without hands returns keeps its hands that far apart
    for seed in range(1_000_000, 1_000_004):
        depth, labels = ho.render_people(seed, people=3, t=2.0)
        centres = [h.center for h in estimator.estimate(depth, labels["camera"], track=False) if h.ok]
        for i, a in enumerate(centres):
            assert all(np.linalg.norm(a - b) >= r for b in centres[:i])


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


def _mirrored(depth, camera):
    w = depth.shape[1]
    return np.ascontiguousarray(depth[:, ::-1]), ho.Camera(camera.fx, camera.fy, (w - 1) - camera.cx, camera.cy, w, depth.shape[0])


def test_an_untracked_call_takes_its_image_alone_and_leaves_the_tracks_as_they_were(root):
    """A hand near the image's centre, then the mirror image of the frame a moment later: the
    mirrored hand lies where the first was, so tracking carries the first hand's side over to
    it; ``track=False`` names it by its own image (a left hand is a right hand's mirror image),
    as an estimator that never saw the first frame does."""
    # a frame the detector sees as a left–right pair: one hand near the centre, and in the
    # mirrored frame one hand of the other side (the detector learnt mirrored frames, but is
    # not mirror-exact in every frame)
    untracked_only = ho.Estimator(detector=str(root / DETECTOR))
    for seed in range(1_000_000, 1_000_400):
        depth, labels = ho.render_scene(seed)
        found = untracked_only.detect(depth, labels["camera"], track=False)
        if len(found) != 1 or abs(found[0].position[0]) >= 0.04:
            continue
        side = found[0].side
        other = {"left": "right", "right": "left"}[side]
        flipped, flipped_camera = _mirrored(depth, labels["camera"])
        mirrored = untracked_only.detect(flipped, flipped_camera, track=False)
        if len(mirrored) == 1 and mirrored[0].side == other:
            break
    else:
        pytest.fail("no frame with one hand detected near the image's centre, mirrored to the other side")
    [alone] = mirrored
    assert alone.track_id == 0
    tracked = ho.Estimator(detector=str(root / DETECTOR))
    [first] = tracked.detect(depth, labels["camera"], stamp=10.0)
    [untracked] = tracked.detect(flipped, flipped_camera, stamp=10.03, track=False)
    assert (untracked.side, untracked.track_id) == (other, 0)
    assert untracked.position == alone.position and untracked.score == alone.score
    # the untracked call left the track alone: the next tracked frame joins it, side and all
    [carried] = tracked.detect(flipped, flipped_camera, stamp=10.06)
    assert (carried.side, carried.track_id) == (side, first.track_id)
    [result] = tracked.estimate(flipped, flipped_camera, stamp=100.0, track=False)
    assert result.side == other and result.user_id == 0 and result.ok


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


def test_min_confidence_leaves_out_the_detected_hands_below_it_and_keeps_the_given_ones(root):
    every = ho.Estimator(detector=str(root / DETECTOR))
    none_below = ho.Estimator(detector=str(root / DETECTOR), min_confidence=0.6)
    kept = found = 0
    for seed in range(1_000_000, 1_000_006):
        depth, labels = ho.render_people(seed, people=2, t=1.0)
        camera = labels["camera"]
        all_hands = [r for r in every.estimate(depth, camera, track=False) if r.ok]
        confident = [r for r in none_below.estimate(depth, camera, track=False) if r.ok]
        for r in all_hands:
            assert 0.0 <= r.confidence <= 1.0 and 0.0 <= r.vote_confidence <= 1.0
            assert r.check_margin_mm is not None and math.isfinite(r.check_margin_mm)
            # the answer's own cost: a mean disagreement, at most the check's 3 cm tolerance
            assert r.check_cost_mm is not None and 0.0 <= r.check_cost_mm <= 30.0
        # the same hands, less those under 0.6
        assert sorted(r.confidence for r in confident) == sorted(r.confidence for r in all_hands if r.confidence >= 0.6)
        found += len(all_hands)
        kept += len(confident)
        # a given hand is answered whatever its confidence
        given = [ho.Hand(side=r.side, position=r.center) for r in all_hands]
        assert len([r for r in none_below.estimate(depth, camera, hands=given) if r.ok]) == len(given)
    assert 0 < kept < found, f"{kept} of {found} kept: the threshold should keep some and drop some"
    for bad in (-0.1, 1.5, math.nan, "high"):
        with pytest.raises(ho.InputError):
            ho.Estimator(min_confidence=bad)
