"""Values derived once per immutable object (:mod:`planners.memo`): a robot's clearance tests
and fingerprint are made once, kept with the robot, and go with it."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from planners import get_preset, memo
from planners.memo import derived
from planners.robot import LEG_NAMES
from planners.stance import Stance


class _Owner:
    pass


def test_a_value_is_derived_once_per_object_and_goes_with_it() -> None:
    calls: list[str] = []
    a, b = _Owner(), _Owner()
    assert derived(a, "k", lambda: calls.append("a") or 1) == 1
    assert derived(a, "k", lambda: calls.append("again") or 2) == 1
    assert derived(a, "other", lambda: calls.append("other") or 4) == 4
    assert derived(b, "k", lambda: calls.append("b") or 3) == 3
    assert calls == ["a", "other", "b"]
    ident = id(a)
    del a
    gc.collect()
    assert ident not in memo._KEPT and id(b) in memo._KEPT


def test_a_robot_makes_each_clearance_test_once_and_shares_it_read_only() -> None:
    robot = get_preset("phantomx")
    idx = Stance.default(robot, ("RF", "RR", "LM")).leg_index
    first = robot.clearance(idx)
    assert robot.clearance(list(idx)) is first
    assert robot.clearance(np.arange(6)) is not first
    assert len(first.hip_x) == 3
    np.testing.assert_array_equal(first.hip_x, robot.hip_body[idx, 0])
    with pytest.raises(ValueError, match="read-only"):
        first.hip_edge[0, 0] = 1.0
    other = robot.model_copy(update={"link_radius": 2 * robot.link_radius})
    assert other.clearance(idx).radius == 2 * first.radius


def test_a_stance_keeps_its_hull_and_leg_indices_read_only() -> None:
    stance = Stance.default(get_preset("phantomx"))
    assert stance.hull() is stance.hull() and stance.leg_index is stance.leg_index
    for a in (stance.hull(), stance.leg_index):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0


def test_recent_keeps_the_most_recently_used_values_and_makes_each_once() -> None:
    calls: list[str] = []
    cache: memo.Recent[int] = memo.Recent(2)
    assert cache.get("a", lambda: calls.append("a") or 1) == 1
    assert cache.get("b", lambda: calls.append("b") or 2) == 2
    assert cache.get("a", lambda: calls.append("a again") or 9) == 1  # a: now the most recent
    assert cache.get("c", lambda: calls.append("c") or 3) == 3  # drops b, the least recent
    assert len(cache) == 2
    assert cache.get("a", lambda: calls.append("a lost") or 9) == 1
    assert cache.get("b", lambda: calls.append("b again") or 5) == 5
    assert calls == ["a", "b", "c", "b again"]


def test_a_pose_checker_is_shared_by_value_of_stance_and_limits_not_across_them() -> None:
    """Requests build their stance and limits anew: equal values share one checker; a changed
    foot, limit or robot gets its own, whose codes are a fresh checker's."""
    from planners.limits import Limits
    from planners.rotations import euler_to_matrix
    from planners.workspace.grid import PoseChecker

    robot = get_preset("phantomx")

    def fresh(**overrides) -> tuple[Stance, Limits]:
        return Stance.default(robot), Limits.from_robot(robot, **overrides)

    first = PoseChecker.shared(robot, *fresh())
    assert PoseChecker.shared(robot, *fresh()) is first
    q_max = robot.q_max.copy()
    q_max[0, 1] -= 0.3
    tighter = PoseChecker.shared(robot, *fresh(q_max=q_max))
    moved = Stance(LEG_NAMES, robot.default_feet_world + [0.004, 0.0, 0.0])
    other_feet = PoseChecker.shared(robot, moved, fresh()[1])
    copy = robot.model_copy(update={"link_radius": 2 * robot.link_radius})
    other_robot = PoseChecker.shared(copy, *fresh())
    assert len({id(c) for c in (first, tighter, other_feet, other_robot)}) == 4
    rng = np.random.default_rng(5)
    E = rng.uniform(-0.5, 0.5, (400, 3))
    p = robot.default_body_position + rng.uniform(-0.02, 0.02, (400, 3))
    R = euler_to_matrix(E)
    for checker, (rb, st, lim) in (
        (first, (robot, *fresh())),
        (tighter, (robot, *fresh(q_max=q_max))),
        (other_feet, (robot, moved, fresh()[1])),
        (other_robot, (copy, *fresh())),
    ):
        np.testing.assert_array_equal(checker.codes(p, R), PoseChecker(rb, st, lim).codes(p, R))
    assert not np.array_equal(first.codes(p, R), tighter.codes(p, R))


def test_support_torques_keep_each_set_of_feet_s_distribution_apart() -> None:
    """The distribution's K⁻¹ is kept per set of feet: two stances, interleaved, each get the
    numpy chain's torques."""
    from planners.statics import support_torques
    from planners.trajectory import map_body_motion

    robot = get_preset("phantomx")
    moved = Stance(LEG_NAMES, robot.default_feet_world + [0.01, -0.02, 0.0])
    stances = [Stance.default(robot), moved, Stance.default(robot, ("RF", "RR", "LM", "LF"))]
    p = robot.default_body_position[None]
    R, z = np.eye(3)[None], np.zeros((1, 3))
    acc = np.array([[0.5, -0.3, 1.0]])
    for stance in stances * 2:
        J = map_body_motion(robot, stance, np.zeros(1), p, z, z, R, z, z).jacobian
        args = (robot, stance.feet_world, p, R, J, acc, z, z)
        np.testing.assert_allclose(
            support_torques(*args), support_torques(*args, engine="numpy"), rtol=0, atol=1e-12
        )


def test_a_robot_s_default_stance_and_limits_are_made_once_and_stay_unchanged() -> None:
    """Every default request shares them (and their hull, edges and the kernels' tables made
    from them); overrides and other robots get their own."""
    from planners.limits import Limits

    robot = get_preset("phantomx")
    stance, lim = Stance.default(robot), Limits.from_robot(robot)
    assert Stance.default(robot) is stance and Limits.from_robot(robot) is lim
    assert Stance.default(robot, ("RF", "RR", "LM")) is not stance
    tighter = Limits.from_robot(robot, friction=0.3)
    assert tighter is not lim and tighter.friction == 0.3 and lim.friction == robot.friction
    other = robot.model_copy(update={"link_radius": 2 * robot.link_radius})
    assert Stance.default(other) is not stance and Limits.from_robot(other) is not lim
    with pytest.raises(ValueError, match="read-only"):
        stance.feet_world[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        lim.velocity[0] = 1.0
