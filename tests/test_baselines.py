"""The paper's baselines, ``step`` and ``linear``: what they return is exactly what they claim
(a jump between the first two samples; constant rates that jump at both ends), and their jumps
are reported where they happen."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.backends.kit import path_derivatives, straight_path
from planners.planning import PlanningProblem, Status, get_backend, plan

PHX = get_preset("phantomx")
GOAL = np.radians([4.0, 5.0, -6.0])


def _solve(name: str, **options):
    pr = PlanningProblem.create(PHX, GOAL, **options)
    return pr, get_backend(name).solve(pr, float("inf"))


def test_step_jumps_between_the_first_two_samples() -> None:
    _, out = _solve("step", dt=0.01)
    traj = out.trajectory
    assert out.status is Status.OK and traj is not None
    t = traj.t
    assert t[0] == 0.0 and len(t) == 11 and t[-1] == pytest.approx(0.1)  # 10 dt by default
    np.testing.assert_allclose(traj.euler[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(traj.euler[1:], np.broadcast_to(GOAL, (10, 3)), atol=1e-12)
    jump = traj.q[1] - traj.q[0]
    # backward differences: the rate is the jump over one period at sample 1, zero elsewhere
    np.testing.assert_allclose(traj.qd[1], jump / 0.01, rtol=1e-9)
    np.testing.assert_array_equal(traj.qd[0], 0.0)
    np.testing.assert_allclose(traj.qd[2:], 0.0, atol=1e-9)
    np.testing.assert_allclose(traj.qdd[1], jump / 0.01**2, rtol=1e-9)
    np.testing.assert_allclose(traj.qdd[2], -jump / 0.01**2, rtol=1e-9)
    np.testing.assert_allclose(traj.qdd[3:], 0.0, atol=1e-6)
    k = np.argmax(np.abs(jump))
    assert out.details["max_velocity_jump"] == pytest.approx(np.abs(jump).max() / 0.01)
    assert out.details["at_time"] == pytest.approx(0.01)
    assert out.details["joint"] == np.array(traj.joint_names)[k]
    assert out.details["T"] == pytest.approx(0.1)


def test_step_with_a_duration() -> None:
    _, out = _solve("step", dt=0.005, duration=0.2)
    assert len(out.trajectory.t) == 41 and out.details["T"] == 0.2


def test_step_is_infeasible_through_plan() -> None:
    pr = PlanningProblem.create(PHX, GOAL, dt=0.01)
    res = plan(pr, "step")
    assert res.status is Status.INFEASIBLE or not res.report.feasible


def test_linear_has_constant_rates_from_the_velocity_limit() -> None:
    pr, out = _solve("linear", dt=0.002)
    traj = out.trajectory
    path = straight_path(pr)
    d1 = path_derivatives(pr, path, np.linspace(0.0, 1.0, 1001)).d1
    T_want = max(float(np.max(np.abs(d1) / pr.limits.velocity)), pr.options.min_duration)
    assert out.details["T"] == pytest.approx(T_want, rel=1e-12)
    t = traj.t
    assert t[0] == 0.0 and t[-1] == pytest.approx(T_want, rel=1e-9)
    # the pose is linear in t: euler = E1 t / T
    np.testing.assert_allclose(traj.euler, np.outer(t / t[-1], GOAL), atol=1e-12)
    # rates: zero at both ends (at rest before and after), the path rate in between
    np.testing.assert_array_equal(traj.qd[0], 0.0)
    np.testing.assert_array_equal(traj.qd[-1], 0.0)
    T = out.details["T"]
    np.testing.assert_allclose(traj.qd[1:-1], traj_qd(pr, t[1:-1] / T) / T, rtol=1e-9, atol=1e-12)
    # the largest joint rate uses the velocity limit (found on 1001 samples of s)
    assert np.max(np.abs(traj.qd[1:-1]) / pr.limits.velocity) > 0.99
    assert np.max(np.abs(traj.qd[1:-1]) / pr.limits.velocity) <= 1.0 + 1e-9
    dt = t[1] - t[0]
    # the jumps, over one sample: the body's angular acceleration ±(E1/T)/dt at the ends
    np.testing.assert_allclose(traj.acceleration, 0.0, atol=1e-15)
    assert out.details["max_velocity_jump"] == pytest.approx(
        np.max(np.abs(np.diff(traj.qd, axis=0)))
    )
    assert out.details["at_time"] in (pytest.approx(t[1]), pytest.approx(t[-1]))
    assert dt == pytest.approx(T / np.ceil(T / 0.002 - 1e-9), rel=1e-9)  # uniform, ≤ dt


def traj_qd(pr: PlanningProblem, s: np.ndarray) -> np.ndarray:
    return path_derivatives(pr, straight_path(pr), s).d1


def test_linear_with_a_duration_and_its_end_accelerations() -> None:
    _, out = _solve("linear", dt=0.01, duration=0.5)
    traj = out.trajectory
    assert out.details["T"] == 0.5 and len(traj.t) == 51
    # ω̇ at the ends: the angular rate jump over one sample; zero in between
    assert np.linalg.norm(traj.omega_dot[0]) > 0 and np.linalg.norm(traj.omega_dot[-1]) > 0
    np.testing.assert_allclose(traj.omega[0], 0.0, atol=1e-15)
    w_mid = traj.omega[1]
    # (W(E) differs by O(dt) between the end sample and its neighbour)
    np.testing.assert_allclose(traj.omega_dot[0], w_mid / 0.01, rtol=5e-3)
    np.testing.assert_allclose(traj.omega_dot[-1], -traj.omega[-2] / 0.01, rtol=5e-3)
    # exactly: at rest at the ends, ω̇ = W(E) Ë with Ë = ±(E1 / T) / dt
    from planners.rotations import euler_rates_to_omega

    jump = GOAL / 0.5 / 0.01
    np.testing.assert_allclose(traj.omega_dot[0], euler_rates_to_omega(np.zeros(3), jump))
    np.testing.assert_allclose(traj.omega_dot[-1], euler_rates_to_omega(GOAL, -jump), rtol=1e-12)


def test_the_baselines_say_they_are_baselines() -> None:
    for name in ("step", "linear"):
        info = get_backend(name).info
        assert info.baseline and info.name == name
    assert get_backend("linear").info.minimal_duration
    assert not get_backend("step").info.minimal_duration


def test_linear_out_of_the_workspace_is_infeasible_with_the_violation() -> None:
    pr = PlanningProblem.create(
        PHX, np.zeros(3), goal_position=PHX.default_body_position + [0.2, 0, 0]
    )
    out = get_backend("linear").solve(pr, float("inf"))
    assert out.status is Status.INFEASIBLE and out.trajectory is None
    assert out.details["violation"]["fraction"] < 1.0


def test_jumps_of_an_all_nan_trajectory() -> None:
    pr = PlanningProblem.create(
        PHX, np.zeros(3), goal_position=PHX.default_body_position + [0.5, 0, 0]
    )
    out = get_backend("step").solve(pr, float("inf"))
    # every rate after the jump is NaN (unreachable): no jump can be measured, and none is made up
    assert np.isnan(out.trajectory.qd[1:]).all()
    assert (out.details["max_velocity_jump"], out.details["at_time"], out.details["joint"]) == (
        None,
        None,
        None,
    )
