"""Pose estimation from measured feet: shapes it refuses, collinear feet, weights."""

from __future__ import annotations

import numpy as np
import pytest

from planners.pose import estimate_pose
from planners.rotations import euler_to_matrix

B = np.array([[0.1, 0.05, -0.1], [0.0, 0.12, -0.1], [-0.1, 0.05, -0.1], [-0.1, -0.05, -0.1]])


@pytest.mark.parametrize(
    ("world", "body"),
    [
        (np.zeros((4, 2)), np.zeros((4, 2))),
        (np.zeros((4, 4)), np.zeros((4, 4))),
        (np.zeros((4, 3)), np.zeros((5, 3))),
        (np.zeros((5, 3)), np.zeros((4, 3))),
        (np.zeros(3), np.zeros(3)),
    ],
)
def test_shapes_that_are_not_n_by_3_are_refused(world, body) -> None:
    with pytest.raises(ValueError, match=r"must both be \(N, 3\)"):
        estimate_pose(world, body)


def test_fewer_than_three_feet_and_collinear_feet_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 3 feet"):
        estimate_pose(B[:2], B[:2])
    line = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.3, 0.0, 0.0]])
    with pytest.raises(ValueError, match="collinear"):
        estimate_pose(line + 1.0, line)
    # collinear to 1e-13 of their extent, at a large scale: still refused (a relative test)
    big = np.array([[0.0, 0.0, 0.0], [1e3, 0.0, 0.0], [3e3, 1e-10, 0.0]])
    with pytest.raises(ValueError, match="collinear"):
        estimate_pose(big + 1.0, big)
    # nearly collinear at a small scale is still a plane: solved
    small = np.array([[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0]])
    R = euler_to_matrix(np.array([0.2, 0.1, -0.1]))
    _, R_est, rms = estimate_pose(small @ R.T + 0.5, small)
    np.testing.assert_allclose(R_est, R, atol=1e-9)
    assert rms < 1e-12


def test_a_known_pose_is_recovered_with_and_without_weights() -> None:
    R = euler_to_matrix(np.array([0.3, -0.1, 0.05]))
    p = np.array([0.02, -0.01, 0.11])
    W = B @ R.T + p
    for weights in (None, np.array([1.0, 2.0, 3.0, 4.0])):
        p_est, R_est, rms = estimate_pose(W, B, weights)
        np.testing.assert_allclose(R_est, R, atol=1e-12)
        np.testing.assert_allclose(p_est, p, atol=1e-12)
        assert rms < 1e-12
    noisy = W.copy()
    noisy[0] += [0.0, 0.0, 0.004]
    _, _, rms = estimate_pose(noisy, B)
    assert 0.0 < rms < 0.004
