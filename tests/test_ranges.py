"""Posture ranges (planners.workspace.ranges): each axis's interval against a dense scan, the
binding past each end against the angle-based check, absolute ends from any pose inside."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.rotations import euler_to_matrix
from planners.workspace import PoseChecker, check_pose
from planners.workspace.ranges import AXES, default_spans, posture_ranges

ROBOT = get_preset("phantomx")
P0 = ROBOT.default_body_position


def _pose(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position, euler) of a 6-vector (ψ, θ, φ, x, y, z)."""
    return x[3:], x[:3]


def _feasible_along(checker: PoseChecker, x0: np.ndarray, k: int, values: np.ndarray) -> np.ndarray:
    """Feasibility of the poses x0 with axis k set to each of ``values`` (PoseChecker)."""
    x = np.repeat(x0[None], len(values), axis=0)
    x[:, k] = values
    return checker.codes(x[:, 3:], euler_to_matrix(x[:, :3])) == 0


def _dense_end(checker, x0, k, sign, end, span) -> float:
    """The end of axis k's interval found by a dense scan from x0: step 1e-4 to near ``end``,
    then 1e-6 about it; the last feasible value before the first failure."""
    far = min(abs(end - x0[k]) + 0.01, span)
    coarse = x0[k] + sign * np.arange(0.0, far + 1e-4, 1e-4)
    ok = _feasible_along(checker, x0, k, coarse)
    first = int(np.argmin(ok)) if not ok.all() else len(ok)
    if first == len(ok):
        return float(coarse[-1])
    fine = coarse[first - 1] + sign * np.arange(0.0, 1e-4 + 1e-6, 1e-6)
    ok = _feasible_along(checker, x0, k, fine)
    return float(fine[int(np.argmin(ok)) - 1])


CASES = {
    "six legs standing": (None, np.zeros(6)),
    "four legs tilted": (["RF", "RR", "LR", "LF"], np.array([0.05, 0.1, -0.05, 0.0, 0.01, 0.0])),
    "three legs": (["RF", "RR", "LM"], np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.01])),
}


@pytest.mark.parametrize("case", CASES)
def test_every_end_is_where_a_dense_scan_finds_the_first_failure(case: str) -> None:
    support, dx = CASES[case]
    stance = Stance.default(ROBOT, support)
    x0 = np.concatenate([np.zeros(3), P0]) + dx
    res = posture_ranges(ROBOT, stance, x0[3:], x0[:3])
    assert res.feasible, res.failures
    checker = PoseChecker(ROBOT, stance)
    spans = default_spans(ROBOT)
    bound = 0
    for k, r in enumerate(res.ranges):
        assert r.axis == AXES[k] and r.value == pytest.approx(x0[k], abs=1e-15)
        for sign, end, b in ((-1.0, r.low, r.low_binding), (1.0, r.high, r.high_binding)):
            dense = _dense_end(checker, x0, k, sign, end, spans[k])
            assert end == pytest.approx(dense, abs=1e-5), (AXES[k], sign, end, dense)
            if b is not None:
                bound += 1
                # the angle-based check (not PoseChecker) agrees on both sides of the end
                inside, past = x0.copy(), x0.copy()
                inside[k], past[k] = end - sign * 1e-7, end + sign * 1e-7
                assert check_pose(ROBOT, stance, *_pose(inside)).feasible
                failing = check_pose(ROBOT, stance, *_pose(past)).failures
                assert b.failures[0] in failing, (AXES[k], b, failing)
    assert bound == 12  # on the PhantomX every axis is bounded inside its span


def test_an_end_names_its_check_leg_and_joint() -> None:
    res = posture_ranges(ROBOT, Stance.default(ROBOT), P0, np.zeros(3))
    by_axis = {r.axis: r for r in res.ranges}
    up = by_axis["z"].high_binding
    assert up is not None and up.check == "joint_position" and up.joint == f"{up.leg}.tibia"
    # raising the body stretches every leg: all six tibias at once, symmetric stance
    assert len(up.failures) == 6
    down = by_axis["z"].low_binding
    assert down is not None and by_axis["z"].low < P0[2] < by_axis["z"].high
    yaw = by_axis["yaw"]
    assert yaw.low_binding is not None and yaw.low_binding.joint.endswith(".coxa")
    assert yaw.low == pytest.approx(-yaw.high, abs=1e-8)  # the standing pose is symmetric


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dx=st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    where=st.floats(0.05, 0.95),
    k=st.integers(0, 5),
)
def test_ends_are_absolute_from_any_pose_inside(dx: list[float], where: float, k: int) -> None:
    """Moving along an axis to any value inside its interval keeps both ends (a sign or an
    offset error in the ends would move them)."""
    stance = Stance.default(ROBOT)
    x0 = np.concatenate([np.zeros(3), P0]) + np.array(dx) * np.array([0.05] * 3 + [0.01] * 3)
    res = posture_ranges(ROBOT, stance, x0[3:], x0[:3])
    if not res.feasible:
        assert not check_pose(ROBOT, stance, *_pose(x0)).feasible
        return
    r = res.ranges[k]
    assert r.low <= r.value <= r.high
    x1 = x0.copy()
    x1[k] = r.low + where * (r.high - r.low)
    again = posture_ranges(ROBOT, stance, x1[3:], x1[:3]).ranges[k]
    assert again.low == pytest.approx(r.low, abs=1e-8) and again.high == pytest.approx(
        r.high, abs=1e-8
    )


def test_a_span_inside_the_interval_ends_it_unbound() -> None:
    spans = np.array([0.1, 0.1, 0.1, 0.01, 0.01, 0.01])
    res = posture_ranges(ROBOT, Stance.default(ROBOT), P0, np.zeros(3), spans=spans)
    for k, r in enumerate(res.ranges):
        assert r.low_binding is None and r.high_binding is None
        assert r.low == pytest.approx(r.value - spans[k], abs=1e-15)
        assert r.high == pytest.approx(r.value + spans[k], abs=1e-15)


def test_an_infeasible_pose_has_failures_not_ranges() -> None:
    stance = Stance.default(ROBOT)
    euler = np.array([0.0, math.radians(35.0), 0.0])
    res = posture_ranges(ROBOT, stance, P0, euler)
    assert not res.feasible and res.ranges == ()
    assert set(res.failures) == set(check_pose(ROBOT, stance, P0, euler).failures)
