"""The verifier's compiled per-leg pass against its numpy form: the same IK reasons (body
clearance included), torques, normal forces, foot drift and manipulability on random motions
and noisy joint angles (some out of reach, some hitting the body, some NaN), for every stance
and both presets; the same reports from ``verify``; and the numpy form where the kernel's
clearance point test does not apply."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.errors import FieldError
from planners.kinematics import IKReason
from planners.planning import PlanningProblem, plan
from planners.rotations import euler_to_matrix
from planners.statics import support_forces
from planners.trajectory import Trajectory, map_body_motion
from planners.verify import verify
from planners.verify_legs import leg_quantities

PHX, MK4 = get_preset("phantomx"), get_preset("pxmark4")
_COM = PHX.model_copy(update={"com_body": (0.02, 0.03, -0.01)})
CASES = {
    "six": (PHX, Stance.default(PHX)),
    "tripod": (PHX, Stance.default(PHX, ("RF", "RR", "LM"))),
    "four": (PHX, Stance.default(PHX, ("RF", "RR", "LR", "LF"))),
    "com_offset": (_COM, Stance.default(_COM)),
    "pxmark4": (MK4, Stance.default(MK4)),
}


def _trajectory(
    robot, stance, seed: int, n: int, reach: float, noise: float, sink: float = 0.0
) -> Trajectory:
    """Random body motion about the standing pose (up to 30°, ``reach`` m; ``sink`` m lower),
    its joint motion by the numpy pass (NaN where out of reach), and q off by ``noise`` rad (so
    the feet drift)."""
    rng = np.random.default_rng(seed)
    E = rng.uniform(-math.radians(30), math.radians(30), (n, 3))
    p = robot.default_body_position + rng.uniform(-reach, reach, (n, 3))
    p[:, 2] -= sink
    v, a = rng.normal(0, 0.2, (n, 3)), rng.normal(0, 3.0, (n, 3))
    w, wd = rng.normal(0, 1.5, (n, 3)), rng.normal(0, 20.0, (n, 3))
    t = np.arange(n) * 1e-3
    traj = map_body_motion(
        robot, stance, t, p, v, a, euler_to_matrix(E), w, wd, engine="numpy"
    ).trajectory
    return replace(traj, q=traj.q + rng.normal(0.0, noise, traj.q.shape))


def _close(x: np.ndarray, y: np.ndarray, rel: float) -> None:
    np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
    scale = 1.0 + np.nanmax(np.abs(y))
    np.testing.assert_allclose(x, y, rtol=0, atol=rel * scale, equal_nan=True)


def _same_quantities(robot, stance, traj) -> np.ndarray:
    fast = leg_quantities(robot, stance, traj)
    ref = leg_quantities(robot, stance, traj, engine="numpy")
    np.testing.assert_array_equal(fast.reason, ref.reason)
    for name in ("tau", "drift", "manipulability", "com"):
        _close(getattr(fast, name), getattr(ref, name), 1e-12)
    assert fast.min_normal_force == pytest.approx(ref.min_normal_force, rel=1e-12, abs=1e-12)
    return ref.reason


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), far=st.booleans())
def test_both_forms_give_the_same_leg_quantities(case: str, seed: int, far: bool) -> None:
    robot, stance = CASES[case]
    traj = _trajectory(robot, stance, seed, 300, 0.09 if far else 0.02, 0.02)
    reason = _same_quantities(robot, stance, traj)
    if far:  # the unreachable codes are compared too, not only reachable legs
        assert (reason != IKReason.OK).any()


def test_every_reason_is_compared() -> None:
    """Feet pulled in under the body and pushed out, and a body sunk below its feet (knees
    behind the hips: links through the hip): every IK reason shows up, the body clearance
    among them, and both forms agree on each sample."""
    rng = np.random.default_rng(3)
    seen: set[int] = set()
    for scale, sink in ((0.35, 0.0), (0.6, 0.0), (1.0, 0.0), (1.5, 0.0), (0.5, 0.17)):
        base = Stance.default(PHX)
        feet = base.feet_world.copy()
        feet[:, :2] *= scale
        feet[:, :2] += rng.uniform(-0.02, 0.02, (len(feet), 2))
        stance = Stance(base.support, feet)
        traj = _trajectory(PHX, stance, int(rng.integers(1 << 31)), 400, 0.05, 0.0, sink)
        seen |= set(np.unique(_same_quantities(PHX, stance, traj)).tolist())
    assert seen == {int(r) for r in IKReason}


def test_planned_foot_forces_and_nan_samples() -> None:
    """With the plan's own foot forces the torques come from them (both forms); NaN angles
    and a NaN pose give NaN outputs in both forms."""
    robot, stance = CASES["six"]
    traj = _trajectory(robot, stance, 11, 200, 0.02, 0.01)
    motion = (traj.acceleration, traj.omega, traj.omega_dot)
    forces = support_forces(robot, stance.feet_world, traj.position, traj.R, *motion)
    forces[:, :, :2] *= 1.5  # not the minimum-norm ones: the torques must follow them
    with_forces = replace(traj, foot_forces=forces)
    _same_quantities(robot, stance, with_forces)
    assert leg_quantities(robot, stance, with_forces).min_normal_force == pytest.approx(
        float(np.nanmin(forces[..., 2]))
    )
    q, position = traj.q.copy(), traj.position.copy()
    q[5, 2], position[9] = np.nan, np.nan
    broken = replace(traj, q=q, position=position)
    _same_quantities(robot, stance, broken)
    fast = leg_quantities(robot, stance, broken)
    assert np.isnan(fast.tau[5, 2]).all() and np.isnan(fast.drift[5, 2])
    assert np.isnan(fast.drift[9]).all()


def test_verify_gives_the_same_report_from_both_forms() -> None:
    """A feasible plan, the same motion with noisy q (drift fails) and an unreachable goal
    (reachability fails, naming legs): checks, statuses and worst cases agree."""
    robot, stance = CASES["six"]
    pr = PlanningProblem.create(robot, np.radians([11.0, 7.0, -7.0]))
    good = plan(pr).trajectory
    noisy = replace(good, q=good.q + 1e-3)
    far = _trajectory(robot, stance, 5, 200, 0.09, 0.0)
    for traj in (good, noisy, far):
        a = verify(robot, stance, traj)
        b = verify(robot, stance, traj, engine="numpy")
        assert a.feasible == b.feasible and a.torque_model == b.torque_model
        for ca, cb in zip(a.checks, b.checks, strict=True):
            assert (ca.name, ca.status, ca.n_failed, ca.detail) == (
                cb.name, cb.status, cb.n_failed, cb.detail
            )  # fmt: skip
            assert ca.first_failure_time == cb.first_failure_time
            if cb.worst is not None and ca.worst is not None:
                assert (ca.worst.sample, ca.worst.leg, ca.worst.joint) == (
                    cb.worst.sample, cb.worst.leg, cb.worst.joint
                )  # fmt: skip
                assert ca.worst.value == pytest.approx(
                    cb.worst.value, rel=1e-9, abs=1e-12, nan_ok=True
                )
    assert verify(robot, stance, good).feasible
    assert not verify(robot, stance, noisy)["foot_drift"].passed
    assert "RF" in verify(robot, stance, far)["reachability"].detail


def test_the_numpy_form_runs_where_the_point_test_does_not_apply() -> None:
    """A hip outside the outline's edge lines, or no link radius: the kernel declines and
    the numpy reasons are used; an unknown engine is named."""
    robot, stance = CASES["six"]
    traj = _trajectory(robot, stance, 2, 100, 0.05, 0.0)
    l1 = float(robot.link_lengths[0])
    assert robot.clearance(stance.leg_index).point_test_applies(l1)
    thin = robot.model_copy(update={"link_radius": 0.0})
    assert not thin.clearance(stance.leg_index).point_test_applies(l1)
    assert not robot.clearance(stance.leg_index).point_test_applies(0.0)  # no coxa
    _same_quantities(thin, stance, traj)
    with pytest.raises(FieldError, match="engine"):
        leg_quantities(robot, stance, traj, engine="numba")


_RATIO = st.one_of(
    st.floats(-2.0, 3.0),
    st.sampled_from([0.0, 1.0, np.nextafter(1.0, 2.0), 2.5, np.inf, -np.inf, np.nan]),
)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 7), st.integers(1, 5), st.data())
def test_the_report_scans_ratios_alike_in_both_forms(n: int, c: int, data) -> None:
    """The worst element (first maximum; the first NaN or +inf, as +inf), the failing samples
    (> 1 or NaN) and the first of them: the compiled scan and the numpy one agree on any ratios,
    ties, NaN and infinities included."""
    from planners.report import scan_ratios
    from planners.report_kernel import scan_ratios as compiled

    flat = np.array(data.draw(st.lists(_RATIO, min_size=n * c, max_size=n * c))).reshape(n, c)
    want, got = scan_ratios(flat), compiled(flat)
    assert (got[0], got[2], got[3]) == (want[0], want[2], want[3])
    assert got[1] == want[1] or (math.isinf(got[1]) and math.isinf(want[1]))
    fails = ~(flat <= 1.0)
    assert want[2] == int(fails.any(axis=1).sum())  # against the definition itself
    assert want[3] == (int(np.flatnonzero(fails.any(axis=1))[0]) if want[2] else -1)
    bad = ~(flat < np.inf)
    if bad.any():
        assert want[0] == int(np.flatnonzero(bad)[0]) and want[1] == np.inf
    else:
        assert want[1] == flat.max() and want[0] == int(np.flatnonzero(flat == flat.max())[0])
