"""The Trajectory type at its boundary (shapes, times, immutability, a short repr) and the body →
joint mapping where a foot is out of reach."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import quintic_trajectory, with_

from planners import Stance, get_preset
from planners.rotations import euler_to_matrix
from planners.trajectory import Trajectory, map_body_motion, map_euler_motion

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)
TRAJ = quintic_trajectory(PHX, STANCE, np.radians([3.0, 4.0, -5.0]), T=0.5, dt=0.05)
N, M = TRAJ.n, len(TRAJ.support)


def test_trajectory_and_mapped_motion_are_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        TRAJ.t = np.zeros(3)  # type: ignore[misc]
    mm = map_euler_motion(
        PHX,
        STANCE,
        TRAJ.t,
        TRAJ.position,
        TRAJ.velocity,
        TRAJ.acceleration,
        TRAJ.euler,
        np.zeros((N, 3)),
        np.zeros((N, 3)),
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        mm.reachable = None  # type: ignore[misc]


def test_the_rotations_follow_the_euler_angles_of_each_trajectory() -> None:
    """R is computed once per trajectory, from its own Euler angles: a copy with other angles
    has other rotations (no rotation cached from the trajectory it was copied from)."""
    np.testing.assert_array_equal(TRAJ.R, euler_to_matrix(TRAJ.euler))
    assert TRAJ.R is TRAJ.R
    other = dataclasses.replace(TRAJ, euler=TRAJ.euler[::-1].copy())
    np.testing.assert_array_equal(other.R, euler_to_matrix(TRAJ.euler[::-1]))
    assert not np.allclose(other.R, TRAJ.R)
    np.testing.assert_array_equal(TRAJ.take(slice(2, 4)).R, TRAJ.R[2:4])


def test_repr_names_the_support_not_the_arrays() -> None:
    forces = with_(TRAJ, foot_forces=np.zeros((N, M, 3)), breaks=np.array([0.1]))
    for tr in (TRAJ, forces):
        text = repr(tr)
        assert text == f"Trajectory(support={TRAJ.support!r})"


@pytest.mark.parametrize(
    "name", ["position", "velocity", "acceleration", "euler", "omega", "omega_dot"]
)
@pytest.mark.parametrize("cols", [2, 4])
def test_body_arrays_of_the_wrong_shape_are_named(name: str, cols: int) -> None:
    with pytest.raises(ValueError, match=rf"trajectory\.{name}: must be shaped \({N}, 3\)"):
        with_(TRAJ, **{name: np.zeros((N, cols))})
    with pytest.raises(ValueError, match=rf"trajectory\.{name}: must be shaped"):
        with_(TRAJ, **{name: np.zeros((N + 1, 3))})


@pytest.mark.parametrize("name", ["q", "qd", "qdd", "foot_forces"])
@pytest.mark.parametrize("shape", [(N, M, 2), (N, M, 4), (N, M - 1, 3), (N, M + 1, 3)])
def test_joint_arrays_of_the_wrong_shape_are_named(name: str, shape) -> None:
    with pytest.raises(ValueError, match=rf"trajectory\.{name}: must be shaped \({N}, {M}, 3\)"):
        with_(TRAJ, **{name: np.zeros(shape)})


def test_arrays_are_stored_as_float() -> None:
    ints = with_(TRAJ, position=np.ones((N, 3), dtype=int), foot_forces=np.ones((N, M, 3), int))
    assert ints.position.dtype == float and ints.foot_forces.dtype == float


def test_times_must_strictly_increase_and_one_sample_is_allowed() -> None:
    t = TRAJ.t.copy()
    t[3] = t[2]  # a repeated time
    with pytest.raises(ValueError, match="strictly increasing"):
        with_(TRAJ, t=t)
    t = TRAJ.t.copy()
    t[3] = t[2] - 1e-3  # going back
    with pytest.raises(ValueError, match="strictly increasing"):
        with_(TRAJ, t=t)
    single = TRAJ.take(slice(1))
    assert single.n == 1 and single.duration == 0.0
    with pytest.raises(ValueError, match="non-empty"):
        TRAJ.take(slice(0))


def test_take_keeps_the_chosen_samples_of_every_field() -> None:
    forces = np.arange(TRAJ.n * len(TRAJ.support) * 3, dtype=float)
    traj = with_(TRAJ, foot_forces=forces.reshape(TRAJ.n, len(TRAJ.support), 3))
    index = np.array([0, 2, TRAJ.n - 1])
    taken = traj.take(index)
    for name in ("t", *Trajectory.BODY, *Trajectory.JOINTS, "foot_forces"):
        np.testing.assert_array_equal(getattr(taken, name), getattr(traj, name)[index])
    assert taken.support == traj.support and taken.n == 3
    with pytest.raises(ValueError, match="strictly increasing"):
        traj.take(index[::-1])  # samples out of order are not a trajectory


def test_duration_is_last_minus_first() -> None:
    late = with_(TRAJ, t=TRAJ.t + 2.0)  # a window that starts at t = 2 s
    assert late.duration == pytest.approx(TRAJ.duration) == pytest.approx(0.5)
    assert late.n == N
    assert late.joint_names[:4] == ["RF.coxa", "RF.femur", "RF.tibia", "RM.coxa"]
    np.testing.assert_allclose(late.R, euler_to_matrix(TRAJ.euler))


def test_unreachable_samples_are_nan_and_the_rest_exact() -> None:
    """A body moving out of reach: q, q̇, q̈ are NaN exactly where a leg is unreachable, and
    equal to the all-reachable mapping elsewhere."""
    n = 30
    t = np.linspace(0.0, 1.0, n)
    p0 = PHX.default_body_position
    x = 0.25 * t**2  # ends 0.25 m forward: the rear legs lose reach
    position = p0 + np.stack([x, 0 * t, 0 * t], axis=1)
    velocity = np.stack([0.5 * t, 0 * t, 0 * t], axis=1)
    acceleration = np.stack([0.5 + 0 * t, 0 * t, 0 * t], axis=1)
    R = np.broadcast_to(np.eye(3), (n, 3, 3))
    z = np.zeros((n, 3))
    mm = map_body_motion(PHX, STANCE, t, position, velocity, acceleration, R, z, z)
    ok = mm.reachable
    assert ok[:3].all() and not ok.all()  # reachable at first, not at the end
    tr = mm.trajectory
    for a in (tr.q, tr.qd, tr.qdd):
        assert np.isnan(a[~ok]).all() and np.isfinite(a[ok]).all()
    np.testing.assert_array_equal(
        mm.jacobian[~ok], np.broadcast_to(np.eye(3), (int((~ok).sum()), 3, 3))
    )
    k = int(np.argmin(ok.all(axis=1)))  # the first sample with an unreachable leg
    head = map_body_motion(
        PHX, STANCE, t[:k], position[:k], velocity[:k], acceleration[:k], R[:k], z[:k], z[:k]
    )
    assert head.reachable.all()
    np.testing.assert_allclose(tr.qd[:k], head.trajectory.qd, atol=1e-12)
    np.testing.assert_allclose(tr.qdd[:k], head.trajectory.qdd, atol=1e-9)
    # on the reachable legs of the partly unreachable samples too: J q̇ = the foot's body rate
    from planners.kinematics import jacobian
    from planners.pose import foot_rate_body

    idx = STANCE.leg_index
    J = jacobian(np.nan_to_num(tr.q), PHX.link_lengths, PHX.eta[idx])
    rate = foot_rate_body(R, z, velocity, position, STANCE.feet_world)
    part = ok & ~ok.all(axis=1, keepdims=True)  # reachable legs of samples with an unreachable one
    assert part.any()
    np.testing.assert_allclose(np.einsum("nmij,nmj->nmi", J, tr.qd)[part], rate[part], atol=1e-12)
