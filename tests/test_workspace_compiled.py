"""The compiled (numba) form of the pose checker against its numpy form: the same failure codes,
bit for bit, on grids and on random poses, for every stance, robot and limit variant that
changes which branch of a test runs; and the numpy form wherever the compiled one does not
apply."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.errors import FieldError
from planners.limits import Limits
from planners.rotations import euler_to_matrix
from planners.workspace import (
    BITS_PER_LEG,
    STABILITY_BIT,
    UNEVALUATED,
    GridSpec,
    PoseChecker,
    grid_poses,
    map_workspace,
)
from planners.workspace import compiled as kernel

PHX = get_preset("phantomx")
MK4 = get_preset("pxmark4")


def _uneven() -> Stance:
    base = Stance.default(PHX)
    feet = base.feet_world.copy()
    feet[:, 2] = [0.01, -0.015, 0.0, 0.02, -0.01, 0.005]
    return Stance(base.support, feet)


def _skewed(robot, support: tuple[str, ...] | None) -> Stance:
    """Default feet moved by a few cm each, so that no polygon is mirror-symmetric."""
    base = Stance.default(robot, support)
    rng = np.random.default_rng(7)
    feet = base.feet_world.copy()
    feet[:, :2] += rng.uniform(-0.03, 0.03, (len(feet), 2))
    return Stance(base.support, feet)


def _limits(**changes: float) -> Limits:
    return replace(Limits.from_robot(PHX), **changes)


def _shifted_limits() -> Limits:
    """Femur and coxa ranges off centre (a sin(mid) ≠ 0 in every femur test)."""
    q_min, q_max = PHX.q_min.copy(), PHX.q_max.copy()
    q_min[:, 1], q_max[:, 1] = -0.4, 1.2
    q_min[:, 0] += 0.2
    return _limits(q_min=q_min, q_max=q_max)


_COM = PHX.model_copy(update={"com_body": (0.02, 0.03, -0.01)})
CASES = {
    "six": (PHX, Stance.default(PHX), None),
    "five": (PHX, Stance.default(PHX, ("RF", "RM", "RR", "LR", "LF")), None),
    "four": (PHX, Stance.default(PHX, ("RF", "RR", "LR", "LF")), None),
    "tripod": (PHX, Stance.default(PHX, ("RF", "RR", "LM")), None),
    "uneven": (PHX, _uneven(), None),
    "com_offset": (_COM, Stance.default(_COM), None),
    "pxmark4": (MK4, Stance.default(MK4), None),
    # the stability bit outside the kernel (margin 0 and below: the signed margin decides)
    "margin_zero": (PHX, Stance.default(PHX), _limits(min_stability_margin=0.0)),
    "margin_negative": (PHX, Stance.default(PHX), _limits(min_stability_margin=-0.02)),
    "singular": (PHX, Stance.default(PHX), _limits(manipulability_floor=0.3)),
    "shifted_limits": (PHX, Stance.default(PHX), _shifted_limits()),
}

# ±35°, ±6 cm and a 12 cm side step: every kind of failure occurs somewhere on this grid
GRID = GridSpec(
    yaw=np.radians(np.linspace(-35, 35, 9)),
    pitch=np.radians(np.linspace(-35, 35, 13)),
    roll=np.radians(np.linspace(-35, 35, 13)),
    dx=np.array([-0.06, 0.0, 0.05]),
    dy=np.array([-0.04, 0.03, 0.12]),
    dz=np.array([-0.06, 0.0, 0.04]),
)


def _kinds(codes: np.ndarray) -> set[str]:
    """The failure kinds present in ``codes``: leg bit names and "stability"."""
    flat = codes.ravel()
    kinds = {"stability"} if np.any(flat >> np.uint64(STABILITY_BIT) & np.uint64(1)) else set()
    for k, what in enumerate(("reach", "coxa", "femur", "tibia", "clearance", "singularity")):
        for i in range(6):
            if np.any(flat >> np.uint64(BITS_PER_LEG * i + k) & np.uint64(1)):
                kinds.add(what)
    return kinds


@pytest.mark.parametrize("case", sorted(CASES))
def test_both_engines_map_the_same_codes_bit_for_bit(case: str) -> None:
    robot, stance, limits = CASES[case]
    checker = PoseChecker(robot, stance, limits)
    assert checker.compiled_applies  # the compiled kernel is what runs here
    fast = map_workspace(robot, stance, GRID, limits)
    ref = map_workspace(robot, stance, GRID, limits, engine="numpy")
    differ = np.flatnonzero(fast.codes != ref.codes)
    assert differ.size == 0, (differ[:5], fast.codes.ravel()[differ[:5]])
    assert 0.002 < ref.feasible_fraction < 0.9
    assert {"reach", "femur", "tibia"} <= _kinds(ref.codes)
    assert kernel.codes.signatures  # compiled, not numpy under another name


@pytest.mark.parametrize("support", [("RF", "RR", "LM"), ("RF", "RR", "LR", "LF"), None])
def test_both_engines_agree_on_the_stability_boundary(support: tuple[str, ...] | None) -> None:
    """A dense grid of body positions (and a few tilts) across the support polygon's edges,
    with the CoM off centre and the feet moved off the symmetric stance: stability decides
    between a sixth and nine tenths of the cells."""
    stance = _skewed(_COM, support)
    d = np.linspace(-0.3, 0.3, 41)
    grid = GridSpec(
        yaw=np.radians([0.0, 10.0]),
        pitch=np.radians([-8.0, 0.0, 5.0]),
        roll=np.radians([0.0, 12.0]),
        dx=d,
        dy=d,
    )
    fast = map_workspace(_COM, stance, grid)
    ref = map_workspace(_COM, stance, grid, engine="numpy")
    np.testing.assert_array_equal(fast.codes, ref.codes)
    unstable = np.mean(ref.codes >> np.uint64(STABILITY_BIT) & np.uint64(1))
    assert 0.15 < unstable < 0.9


def test_the_grid_covers_every_kind_of_failure() -> None:
    """Across the cases, each failure kind occurs (so each of the kernel's tests is compared)."""
    seen: set[str] = set()
    for robot, stance, limits in CASES.values():
        seen |= _kinds(map_workspace(robot, stance, GRID, limits, engine="numpy").codes)
    assert seen == {"reach", "coxa", "femur", "tibia", "clearance", "singularity", "stability"}


@pytest.mark.parametrize("case", ["six", "tripod", "com_offset", "pxmark4", "margin_negative"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_both_engines_agree_on_random_poses(case: str, seed: int) -> None:
    """Poses off any grid (random orientations up to 45°, translations up to 8 cm), in one call
    longer than the kernel's chunk and not a multiple of it."""
    robot, stance, limits = CASES[case]
    rng = np.random.default_rng(seed)
    n = 700
    E = rng.uniform(-math.radians(45), math.radians(45), (n, 3))
    p = robot.default_body_position + rng.uniform(-0.08, 0.08, (n, 3))
    R = euler_to_matrix(E)
    fast = PoseChecker(robot, stance, limits).codes(p, R)
    ref = PoseChecker(robot, stance, limits, engine="numpy").codes(p, R)
    np.testing.assert_array_equal(fast, ref)


def test_where_the_compiled_kernel_does_not_apply_the_numpy_form_runs() -> None:
    """No link radius (the interval rule of the clearance test): not the compiled case, and
    the answer is the numpy form's."""
    robot = PHX.model_copy(update={"link_radius": 0.0})
    stance = Stance.default(robot)
    assert not PoseChecker(robot, stance).compiled_applies
    p, R = grid_poses(robot, GRID)
    np.testing.assert_array_equal(
        PoseChecker(robot, stance).codes(p, R),
        PoseChecker(robot, stance, engine="numpy").codes(p, R),
    )


def test_an_unknown_engine_is_refused_by_name() -> None:
    with pytest.raises(FieldError, match=r"engine: must be one of .*'numba'"):
        PoseChecker(PHX, Stance.default(PHX), engine="numba")


def test_the_compiled_path_honours_the_deadline_between_its_calls() -> None:
    import time

    p, R = grid_poses(PHX, GRID)
    codes = PoseChecker(PHX, Stance.default(PHX)).codes(p, R, deadline=time.perf_counter() - 1)
    assert np.all(codes == UNEVALUATED)
