"""Values derived once per immutable object (:mod:`planners.memo`): a robot's clearance tests
and fingerprint are made once, kept with the robot, and go with it."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from planners import get_preset, memo
from planners.memo import derived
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
