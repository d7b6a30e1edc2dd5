"""The compiled joint pass against the numpy one: the same q, q̇, q̈, Jacobians and reach on random
body motions (some out of reach), for every stance and both presets; and against finite
differences of its own angles, so that a wrong sign in either form shows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.errors import FieldError
from planners.rotations import euler_to_matrix
from planners.trajectory import map_body_motion, map_euler_motion

PHX, MK4 = get_preset("phantomx"), get_preset("pxmark4")
CASES = {
    "six": (PHX, Stance.default(PHX)),
    "tripod": (PHX, Stance.default(PHX, ("RF", "RR", "LM"))),
    "four": (PHX, Stance.default(PHX, ("RF", "RR", "LR", "LF"))),
    "pxmark4": (MK4, Stance.default(MK4)),
}


def _motion(robot, seed: int, n: int, reach: float, angle: float = 30.0):
    """Random body motion about the standing pose: orientations up to ``angle`` (°),
    translations up to ``reach`` (m), rates and accelerations of a fast transition."""
    rng = np.random.default_rng(seed)
    E = rng.uniform(-math.radians(angle), math.radians(angle), (n, 3))
    p = robot.default_body_position + rng.uniform(-reach, reach, (n, 3))
    v, a = rng.normal(0, 0.2, (n, 3)), rng.normal(0, 3.0, (n, 3))
    w, wd = rng.normal(0, 1.5, (n, 3)), rng.normal(0, 20.0, (n, 3))
    return p, v, a, euler_to_matrix(E), w, wd


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), far=st.booleans())
def test_both_engines_give_the_same_joint_motion(case: str, seed: int, far: bool) -> None:
    robot, stance = CASES[case]
    p, v, a, R, w, wd = _motion(robot, seed, 300, 0.09 if far else 0.02)
    t = np.arange(len(p)) * 1e-3
    fast = map_body_motion(robot, stance, t, p, v, a, R, w, wd)
    ref = map_body_motion(robot, stance, t, p, v, a, R, w, wd, engine="numpy")
    np.testing.assert_array_equal(fast.reachable, ref.reachable)
    if far:
        assert not ref.reachable.all()  # the unreachable branch is compared too
    for name, tol in (("q", 1e-13), ("qd", 1e-9), ("qdd", 1e-6)):
        x, y = getattr(fast.trajectory, name), getattr(ref.trajectory, name)
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
        scale = 1.0 + np.nanmax(np.abs(y))
        np.testing.assert_allclose(x, y, rtol=0, atol=tol * scale, equal_nan=True)
    np.testing.assert_allclose(fast.jacobian, ref.jacobian, rtol=0, atol=1e-15)


def test_the_compiled_rates_are_the_derivatives_of_its_angles() -> None:
    """Central differences of q and q̇ along a smooth motion against the pass's own q̇, q̈."""
    n, h = 401, 1e-4
    t = np.linspace(0.0, 0.4, n)
    amp_E, amp_p = np.radians([8.0, -6.0, 5.0]), np.array([0.015, -0.01, 0.012])

    def at(shift: float):
        tt = t + shift
        ss = np.sin(2 * math.pi * tt / 0.4)
        dss = 2 * math.pi / 0.4 * np.cos(2 * math.pi * tt / 0.4)
        ddss = -((2 * math.pi / 0.4) ** 2) * ss
        E, Ed, Edd = (np.outer(x, amp_E) for x in (ss, dss, ddss))
        p = PHX.default_body_position + np.outer(ss, amp_p)
        return map_euler_motion(
            PHX, Stance.default(PHX), tt, p, np.outer(dss, amp_p), np.outer(ddss, amp_p), E, Ed, Edd
        ).trajectory

    mid, hi, lo = at(0.0), at(h), at(-h)
    assert np.isfinite(mid.q).all()
    # O(h²) truncation: about 1e-7 of the largest value at h = 1e-4 on this motion
    for fd, exact in (((hi.q - lo.q) / (2 * h), mid.qd), ((hi.qd - lo.qd) / (2 * h), mid.qdd)):
        np.testing.assert_allclose(fd, exact, rtol=0, atol=1e-6 * np.abs(exact).max())


def test_an_unknown_engine_is_refused_by_name() -> None:
    z = np.zeros((1, 3))
    R = np.eye(3)[None]
    with pytest.raises(FieldError, match=r"engine: must be one of"):
        map_body_motion(PHX, Stance.default(PHX), np.zeros(1), z, z, z, R, z, z, engine="jit")


_COM = PHX.model_copy(update={"com_body": (0.02, -0.015, -0.01)})


@pytest.mark.parametrize(
    ("robot", "support"),
    [(PHX, None), (_COM, None), (_COM, ("RF", "RR", "LM")), (MK4, ("RF", "RM", "LR", "LF"))],
)
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_both_engines_give_the_same_support_torques(robot, support, seed: int) -> None:
    """Two body motions stacked on one set of poses (motion i at pose i % n), a CoM off the
    body origin and the robot's inertia: the compiled torques equal the numpy chain of
    body_wrench, foot_forces_min_norm and joint_torques."""
    from planners.statics import support_torques

    stance = Stance.default(robot, support)
    p, v, a, R, w, wd = _motion(robot, seed, 120, 0.01, angle=8.0)
    mm = map_body_motion(robot, stance, np.arange(120) * 1e-3, p, v, a, R, w, wd)
    assert mm.reachable.all()
    rng = np.random.default_rng(seed)
    acc = np.concatenate([a, rng.normal(0, 3.0, a.shape)])
    om = np.concatenate([w, np.zeros_like(w)])
    omd = np.concatenate([wd, rng.normal(0, 20.0, wd.shape)])
    args = (robot, stance.feet_world, p, R, mm.jacobian, acc, om, omd)
    fast = support_torques(*args)
    ref = support_torques(*args, engine="numpy")
    assert fast.shape == ref.shape == (240, stance.n, 3)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
