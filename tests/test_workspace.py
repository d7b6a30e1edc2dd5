from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import brentq

from planners import LEG_NAMES, Stance, get_preset
from planners.limits import Limits
from planners.plot import workspace_slice_png
from planners.rotations import euler_to_matrix
from planners.workspace import (
    CATEGORIES,
    GridSpec,
    PoseChecker,
    check_pose,
    failure_names,
    grid_poses,
    map_workspace,
    max_tilt,
    path_limit,
    tripod_intersection,
)

deg = math.radians


def uneven(robot, support, heights):
    """Default feet of ``support`` with ground heights ``heights`` (m)."""
    base = Stance.default(robot, support)
    feet = base.feet_world.copy()
    feet[:, 2] = heights
    return Stance(base.support, feet)


def offset_com(robot, com):
    return robot.model_copy(update={"com_body": tuple(com)})


PHX = get_preset("phantomx")
CASES = {
    "six": (PHX, Stance.default(PHX)),
    "five": (PHX, Stance.default(PHX, ("RF", "RM", "RR", "LR", "LF"))),
    "four": (PHX, Stance.default(PHX, ("RF", "RR", "LR", "LF"))),
    "tripod": (PHX, Stance.default(PHX, ("RF", "RR", "LM"))),
    "uneven": (PHX, uneven(PHX, None, [0.01, -0.015, 0.0, 0.02, -0.01, 0.005])),
    "com_offset": (offset_com(PHX, (0.02, 0.03, -0.01)), Stance.default(PHX)),
    "pxmark4": (get_preset("pxmark4"), Stance.default(get_preset("pxmark4"))),
}


@pytest.mark.parametrize("case", sorted(CASES))
@given(
    E=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.45, 0.45), st.floats(-0.45, 0.45)),
    d=st.tuples(st.floats(-0.04, 0.04), st.floats(-0.04, 0.04), st.floats(-0.05, 0.05)),
)
def test_kernel_agrees_with_pointwise_angle_checks(case, E, d) -> None:
    robot, stance = CASES[case]
    p = robot.default_body_position + np.array(d)
    kernel = PoseChecker(robot, stance).codes(p[None], euler_to_matrix(np.array(E))[None])[0]
    point = check_pose(robot, stance, p, np.array(E))
    assert failure_names(int(kernel)) == list(point.failures)


def test_grid_mask_agrees_with_pointwise_checks_everywhere(rng) -> None:
    robot, stance = CASES["uneven"]
    grid = GridSpec(
        yaw=np.radians([-10, 0, 15]),
        pitch=np.radians(np.linspace(-25, 25, 11)),
        roll=np.radians(np.linspace(-25, 25, 11)),
        dz=np.array([-0.02, 0.0, 0.03]),
    )
    ws = map_workspace(robot, stance, grid)
    assert ws.codes.shape == (1, 1, 3, 3, 11, 11)
    p, R = grid_poses(robot, grid)
    from planners.rotations import matrix_to_euler

    E = matrix_to_euler(R)
    flat = ws.codes.ravel()
    assert 0.05 < ws.feasible_fraction < 0.95  # both kinds of cell are present
    for k in rng.choice(len(p), 150, replace=False):
        assert failure_names(int(flat[k])) == list(check_pose(robot, stance, p[k], E[k]).failures)


@pytest.mark.parametrize("case", ["six", "uneven", "pxmark4", "com_offset"])
def test_direct_equals_tripod_intersection_where_every_leg_is_covered(case) -> None:
    robot, stance = CASES[case]
    a = np.radians(np.linspace(-30, 30, 15))
    p, R = grid_poses(robot, GridSpec(a, a, a, dz=np.array([-0.02, 0.02])))
    cmp = tripod_intersection(robot, stance, p, R)
    assert cmp.covered.mean() > 0.5
    np.testing.assert_array_equal(cmp.direct[cmp.covered], cmp.tripod[cmp.covered])
    assert 0.0 < cmp.direct.mean() < 1.0


@pytest.mark.parametrize(
    ("support", "uncovered"),
    [
        # the CoM lies on the RM-LM line: RM is in no stable tripod
        (("RF", "RM", "RR", "LM"), ("RM",)),
        # without LM, only {RM, LR, LF} holds the CoM with margin: RF and RR are uncovered
        (("RF", "RM", "RR", "LR", "LF"), ("RF", "RR")),
    ],
)
def test_tripod_intersection_ignores_a_leg_in_no_stable_tripod(support, uncovered) -> None:
    """The literal ∩ Q_T never checks the joints of a leg in no stable tripod; the direct
    definition does, so they differ exactly at poses where only such legs fail."""
    robot = PHX
    stance = Stance.default(robot, support)
    a = np.radians(np.linspace(-30, 30, 21))
    p, R = grid_poses(robot, GridSpec(np.zeros(1), a, a))
    cmp = tripod_intersection(robot, stance, p, R)
    assert not cmp.covered.any()
    differ = cmp.tripod & ~cmp.direct
    assert differ.any()
    codes = PoseChecker(robot, stance).codes(p, R)
    for k in np.nonzero(differ)[0]:
        names = failure_names(int(codes[k]))
        assert names and all(n.split(".")[0] in uncovered for n in names), names


def test_lift_limit_matches_tibia_geometry() -> None:
    """Rising straight up, every tibia straightens; θ3 = −23° (the limit) at a height that
    follows from the law of cosines."""
    robot, stance = PHX, Stance.default(PHX)
    l1, l2, l3 = robot.link_lengths
    xp = 0.12 - l1
    A = math.cos(robot.q_max[0, 2] + math.pi)
    D = math.sqrt(l2**2 + l3**2 - 2 * l2 * l3 * A)
    dz_star = math.sqrt(D**2 - xp**2) - robot.standing.body_height
    p0 = robot.default_body_position
    res = path_limit(robot, stance, (p0, np.zeros(3)), (p0 + [0, 0, 0.15], np.zeros(3)))
    assert res.fraction * 0.15 == pytest.approx(dz_star, abs=1e-8)
    assert sorted(res.failures) == sorted(f"{leg}.tibia" for leg in LEG_NAMES)


def test_max_tilt_matches_independent_root_find() -> None:
    """Largest sideways tilt against a bisection of the angle-based pointwise check."""
    robot, stance = PHX, Stance.default(PHX)
    angle, failures = max_tilt(robot, stance, 0.0)

    def slack(a: float) -> float:
        pf = check_pose(robot, stance, robot.default_body_position, np.array([0.0, a, 0.0]))
        return 1.0 if pf.feasible else -1.0

    ref = brentq(slack, 0.0, deg(89.0), xtol=1e-12)
    assert angle == pytest.approx(ref, abs=1e-7)
    assert failures
    assert deg(3) < angle < deg(60)
    # symmetric robot: tilting the other way reaches the same angle
    assert max_tilt(robot, stance, math.pi)[0] == pytest.approx(angle, abs=1e-7)


def test_path_limit_on_a_feasible_and_an_infeasible_start() -> None:
    robot, stance = PHX, Stance.default(PHX)
    p0 = robot.default_body_position
    ok = path_limit(robot, stance, (p0, np.zeros(3)), (p0, np.radians([5, 3, -3])))
    assert ok.fraction == 1.0 and ok.failures == ()
    bad = path_limit(robot, stance, (p0, np.radians([0, 60, 0])), (p0, np.zeros(3)))
    assert not bad.start_feasible and bad.fraction == 0.0 and bad.failures


def test_com_offset_changes_stability_but_centred_rotation_does_not() -> None:
    robot, stance = PHX, Stance.default(PHX, ("RF", "RR", "LM"))
    p0 = robot.default_body_position
    for E in (np.zeros(3), np.radians([10, 0, 0]), np.radians([0, 8, -6])):
        assert check_pose(robot, stance, p0, E).margin == pytest.approx(
            check_pose(robot, stance, p0, np.zeros(3)).margin
        )
    heavy = offset_com(robot, (0.0, 0.0, -0.05))  # CoM below the body origin
    m0 = check_pose(heavy, stance, p0, np.zeros(3)).margin
    m1 = check_pose(heavy, stance, p0, np.radians([0, 15, 0])).margin
    assert m1 != pytest.approx(m0)
    m0 = check_pose(robot, stance, p0, np.zeros(3)).margin
    lim = Limits.from_robot(robot, min_stability_margin=m0 + 1e-3)  # just past the margin
    ws = map_workspace(robot, stance, GridSpec(np.zeros(1), np.zeros(1), np.zeros(1)), lim)
    assert ws.failure_counts() == {"stability": 1}


def test_failure_counts_and_png_slice() -> None:
    robot, stance = PHX, Stance.default(PHX)
    a = np.radians(np.linspace(-30, 30, 31))
    ws = map_workspace(robot, stance, GridSpec(np.radians([0.0]), a, a))
    counts = ws.failure_counts()
    assert counts and all(v > 0 for v in counts.values())
    assert ws.mask[0, 0, 0, 0, 15, 15]  # level pose
    png = workspace_slice_png(ws)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    import io

    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(png))
    assert img.shape[0] > 200 and img.shape[1] > 200
    assert len(np.unique(img.reshape(-1, img.shape[-1]), axis=0)) > 3


def test_deadline_leaves_cells_unevaluated_and_says_so() -> None:
    import time

    robot, stance = PHX, Stance.default(PHX)
    a = np.radians(np.linspace(-20, 20, 41))
    grid = GridSpec(a, a, a)
    late = map_workspace(robot, stance, grid, deadline=time.perf_counter() - 1.0)
    assert not late.complete and late.evaluated_fraction == 0.0
    assert late.failure_counts() == {} and late.feasible_fraction == 0.0
    assert (late.binding() == CATEGORIES.index("unevaluated")).all()  # in the PNG legend
    full = map_workspace(robot, stance, grid, deadline=time.perf_counter() + 60.0)
    assert full.complete and full.evaluated_fraction == 1.0
    assert full.feasible_fraction == map_workspace(robot, stance, grid).feasible_fraction
