"""The Python extension imports beside rospy, tf2_ros and torch, and agrees with the Rust core."""

import math

import pytest

import hand_orientation

XTION = dict(fx=570.3422, fy=570.3422, cx=319.5, cy=239.5)


def test_imports_in_one_process_with_rospy_tf2_and_torch():
    import rospy  # noqa: F401
    import tf2_ros  # noqa: F401
    import torch

    # torch and our libtorch-linked core must coexist; torch must still compute.
    assert torch.ones(2, 2).sum().item() == 4.0
    assert hand_orientation.__version__


def test_principal_point():
    u, v = hand_orientation.project((0.0, 0.0, 2.0), **XTION)
    assert (u, v) == (319.5, 239.5)


@pytest.mark.parametrize("point", [(0.1, -0.2, 1.5), (-1.0, 0.7, 3.4), (0.0, 0.0, 0.8)])
def test_unproject_inverts_project(point):
    pixel = hand_orientation.project(point, **XTION)
    back = hand_orientation.unproject(pixel, point[2], **XTION)
    assert all(math.isclose(a, b, abs_tol=1e-12) for a, b in zip(back, point))


@pytest.mark.parametrize("z", [0.0, -1.0, float("nan")])
def test_points_behind_the_camera_raise(z):
    with pytest.raises(hand_orientation.Error, match="behind the camera"):
        hand_orientation.project((0.1, 0.1, z), **XTION)


def test_bad_intrinsics_raise():
    with pytest.raises(hand_orientation.Error, match="focal lengths"):
        hand_orientation.project((0.0, 0.0, 1.0), fx=0.0, fy=570.0, cx=319.5, cy=239.5)
