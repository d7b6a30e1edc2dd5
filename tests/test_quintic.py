from __future__ import annotations

import math

import numpy as np
import pytest

from planners import Stance, get_preset
from planners.kinematics import ik
from planners.limits import Limits
from planners.paths import quintic_s
from planners.planning import (
    BodyState,
    PlanningProblem,
    Status,
    backend_names,
    get_backend,
    list_backends,
    plan,
)
from planners.pose import feet_hip_from_pose
from planners.rotations import euler_to_matrix
from planners.statics import foot_forces_min_norm
from planners.trajectory import Trajectory, map_body_motion
from planners.verify import verify
from planners.workspace import GridSpec, grid_poses, map_workspace

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
RATE_CHECKS = ("joint_velocity", "joint_acceleration", "joint_jerk", "joint_torque", "torque_speed")


def _static_torque_peak() -> np.ndarray:
    """Largest quasi-static |τ| per joint type on the G path (at rest, no dynamics)."""
    from planners.backends.kit import path_derivatives, straight_path

    pr = PlanningProblem.create(PHX, G)
    pd = path_derivatives(pr, straight_path(pr), np.linspace(0.0, 1.0, 401))
    return np.abs(pd.tau).max(axis=(0, 1))


LIMIT_CASES = {
    "acceleration": {},
    "velocity": {"acceleration": np.full(3, 1e3), "omega_no_load": np.full(3, np.inf)},
    "torque_speed": {"acceleration": np.full(3, 1e3), "velocity": np.full(3, 10.0)},
    "jerk": {"jerk": np.full(3, 150.0)},
    # 5 % over the torque at rest: only the Newton–Euler wrench's dynamic part can bind
    "torque": {
        "torque": 1.05 * _static_torque_peak(),
        "acceleration": np.full(3, 1e3),
        "velocity": np.full(3, 50.0),
        "omega_no_load": np.full(3, np.inf),
    },
}


def problem(goal=G, **kw) -> PlanningProblem:
    limits = kw.pop("limits", None)
    return PlanningProblem.create(PHX, goal, limits=limits, **kw)


def dense_trajectory(pr: PlanningProblem, T: float, n: int = 4001) -> Trajectory:
    """The quintic at T on a dense grid, built independently of the back-end's code."""
    from planners.paths import PosturePath

    st, g = pr.start, pr.goal
    path = PosturePath(st.position, st.euler, g.position, g.euler, pr.options.path)
    t = np.linspace(0, T, n)
    s, s1, s2, _ = quintic_s(t / T)
    m = path.motion(s, s1 / T, s2 / T**2)
    return map_body_motion(
        pr.robot, pr.stance, t, m.position, m.velocity, m.acceleration, m.R, m.omega, m.omega_dot
    ).trajectory


def rates_ok(pr: PlanningProblem, T: float) -> bool:
    rep = verify(pr.robot, pr.stance, dense_trajectory(pr, T), pr.limits)
    return all(rep[c].passed for c in RATE_CHECKS)


@pytest.mark.parametrize("path", ["euler", "geodesic"])
def test_boundary_conditions_are_exact(path) -> None:
    res = plan(problem(path=path))
    assert res.status == Status.OK, res.message
    tr = res.trajectory
    for k, E in ((0, np.zeros(3)), (-1, G)):
        feet = feet_hip_from_pose(
            tr.position[k], euler_to_matrix(E), Stance.default(PHX).feet_world, PHX.hip_body
        )
        np.testing.assert_allclose(tr.q[k], ik(feet, PHX.link_lengths, PHX.eta).q, atol=1e-12)
        np.testing.assert_allclose(tr.euler[k], E, atol=1e-12)
        np.testing.assert_allclose(tr.qd[k], 0, atol=1e-12)
        np.testing.assert_allclose(tr.qdd[k], 0, atol=1e-12)
        np.testing.assert_allclose(tr.omega[k], 0, atol=1e-12)
    assert tr.t[0] == 0 and tr.t[-1] == pytest.approx(res.details["T"], abs=1e-15)
    assert np.all(np.diff(tr.t) <= 0.01 + 1e-15)


@pytest.mark.parametrize("binding", sorted(LIMIT_CASES))
def test_closed_form_matches_tight_bisection(binding) -> None:
    pr = problem(limits=Limits.from_robot(PHX, **LIMIT_CASES[binding]))
    res = plan(pr)
    assert res.status == Status.OK, res.message
    assert res.details["bounds"]["binding"]["limit"] == binding
    T_cf = res.details["T"]
    lo, hi = 0.01, 10.0
    assert not rates_ok(pr, lo) and rates_ok(pr, hi)
    while hi - lo > 1e-9:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if rates_ok(pr, mid) else (mid, hi)
    assert abs(T_cf - hi) < 1e-6, (T_cf, hi)


@pytest.mark.parametrize("binding", sorted(LIMIT_CASES))
def test_binding_limit_is_active_and_nothing_exceeds_on_a_dense_check(binding) -> None:
    pr = problem(limits=Limits.from_robot(PHX, **LIMIT_CASES[binding]))
    res = plan(pr)
    check = {
        "acceleration": "joint_acceleration",
        "velocity": "joint_velocity",
        "torque_speed": "torque_speed",
        "jerk": "joint_jerk",
        "torque": "joint_torque",
    }[binding]
    rep = verify(PHX, pr.stance, dense_trajectory(pr, res.details["T"], 8001), pr.limits)
    assert rep.feasible, rep.summary()
    assert 1 - 1e-3 <= rep[check].worst.ratio <= 1.0
    assert rep[check].worst.joint == res.details["bounds"]["binding"]["joint"]
    # and the returned trajectory itself
    assert res.report.feasible
    assert res.report["foot_drift"].worst.value <= 1e-9


def test_iterative_search_agrees_within_its_step() -> None:
    T_cf = plan(problem()).details["T"]
    for step in (0.05, 0.01, 0.002):
        res = plan(problem(t_search="iterative", iterative_step=step))
        assert res.status == Status.OK
        assert T_cf - 1e-9 <= res.details["T"] < T_cf + step + 1e-9
        assert res.details["iterations"] == math.ceil(T_cf / step - 1e-9)


def test_fixed_duration_too_short_is_infeasible_with_minimum_T() -> None:
    T_min = plan(problem()).details["T"]
    res = plan(problem(duration=0.8 * T_min))
    assert res.status == Status.INFEASIBLE
    assert res.details["min_feasible_T"] == pytest.approx(T_min)
    assert res.report["joint_acceleration"].status == "failed"
    assert f"{T_min:.4f}" in res.message
    ok = plan(problem(duration=1.5 * T_min))
    assert ok.status == Status.OK and ok.details["T"] == 1.5 * T_min


def test_min_duration_floor() -> None:
    res = plan(problem(min_duration=2.0))
    assert res.status == Status.OK and res.details["T"] == pytest.approx(2.0)
    assert res.details["bounds"]["binding"]["limit"] == "min_duration"


def test_goal_outside_workspace_names_the_violation() -> None:
    res = plan(problem(np.radians([0.0, 40.0, 0.0])))
    assert res.status == Status.INFEASIBLE and res.trajectory is None
    v = res.details["violation"]
    assert v["constraint"] in ("joint_position", "reachability", "singularity")
    assert v["leg"] in Stance.default(PHX).support and 0 < v["fraction"] < 1
    assert v["leg"] in res.message


def test_path_leaving_the_workspace_on_the_way() -> None:
    """Both ends feasible, the straight path between them is not."""
    stance = Stance.default(PHX)
    a = np.radians(np.linspace(-25, 25, 11))
    grid = GridSpec(a, a, a)
    ws = map_workspace(PHX, stance, grid)
    _, R = grid_poses(PHX, grid)
    from planners.rotations import matrix_to_euler

    E = matrix_to_euler(R)[ws.mask.ravel()]
    rng = np.random.default_rng(3)
    for _ in range(2000):
        i, j = rng.choice(len(E), 2, replace=False)
        start = BodyState(PHX.default_body_position, E[i])
        res = plan(PlanningProblem.create(PHX, E[j], start=start))
        if res.status == Status.INFEASIBLE:
            v = res.details["violation"]
            assert 0 < v["fraction"] < 1 and v["constraint"] and v["failures"]
            return
    pytest.fail("no path leaving Q_N found")


def test_peak_to_mean_velocity_ratio_is_1_875_when_one_joint_dominates() -> None:
    # a pure body lift: every leg's motion is nearly linear in s for a small lift
    lift = PHX.default_body_position + [0, 0, 0.002]
    res = plan(problem(np.zeros(3), goal_position=lift, dt=1e-4))  # sample the τ = 0.5 peak
    assert res.status == Status.OK
    from planners.metrics import peak_to_mean_velocity

    assert peak_to_mean_velocity(res.trajectory) == pytest.approx(1.875, rel=2e-3)


def test_retargeting_is_continuous_at_the_start() -> None:
    start = BodyState(
        position=PHX.default_body_position,
        euler=np.radians([1.0, 2.0, -1.0]),
        velocity=np.array([0.0, 0.01, -0.005]),
        acceleration=np.array([0.02, 0.0, 0.01]),
        omega=np.array([0.05, -0.1, 0.08]),
        omega_dot=np.array([0.2, 0.1, -0.3]),
    )
    res = plan(PlanningProblem.create(PHX, G, start=start))
    assert res.status == Status.OK, res.message
    assert res.details["retarget"] and res.report.feasible
    tr = res.trajectory
    at0 = map_body_motion(
        PHX,
        Stance.default(PHX),
        np.zeros(1),
        start.position[None],
        start.velocity[None],
        start.acceleration[None],
        euler_to_matrix(start.euler)[None],
        start.omega[None],
        start.omega_dot[None],
    ).trajectory
    np.testing.assert_allclose(tr.q[0], at0.q[0], atol=1e-12)
    np.testing.assert_allclose(tr.qd[0], at0.qd[0], atol=1e-10)
    np.testing.assert_allclose(tr.qdd[0], at0.qdd[0], atol=1e-8)
    np.testing.assert_allclose(tr.omega[0], start.omega, atol=1e-12)
    np.testing.assert_allclose(tr.qd[-1], 0, atol=1e-10)
    # the search found a (near-)minimal T: 10 % shorter fails
    short = plan(PlanningProblem.create(PHX, G, start=start, duration=0.9 * res.details["T"]))
    assert short.status == Status.INFEASIBLE


def test_retargeting_needs_euler_path() -> None:
    start = BodyState(PHX.default_body_position, np.zeros(3), omega=np.array([0.1, 0, 0]))
    with pytest.raises(ValueError, match="euler"):
        plan(PlanningProblem.create(PHX, G, start=start, path="geodesic"))


def test_geodesic_equals_euler_for_a_pure_yaw() -> None:
    goal = np.radians([12.0, 0, 0])
    a, b = plan(problem(goal)), plan(problem(goal, path="geodesic"))
    np.testing.assert_allclose(a.trajectory.q, b.trajectory.q, atol=1e-12)
    assert a.details["T"] == pytest.approx(b.details["T"], rel=1e-12)


def test_baselines_report_their_discontinuities() -> None:
    infos = {i.name: i for i in list_backends()}
    assert infos["step"].baseline and infos["linear"].baseline and not infos["quintic"].baseline
    step = plan(problem(), "step")
    assert step.status == Status.INFEASIBLE
    assert step.report["joint_velocity"].first_failure_time == pytest.approx(step.trajectory.t[1])
    lin = plan(problem(), "linear")
    assert lin.status == Status.INFEASIBLE
    assert lin.report["joint_velocity"].status == "passed"  # its T is chosen for velocity
    acc = lin.report["joint_acceleration"]
    assert acc.status == "failed" and acc.first_failure_time == 0.0
    assert lin.details["max_velocity_jump"] > 1.0


def test_registry() -> None:
    assert {"quintic", "step", "linear"} <= set(backend_names())
    with pytest.raises(KeyError, match="unknown backend 'nope'"):
        get_backend("nope")


def test_budget_exceeded_is_a_status() -> None:
    res = plan(problem(t_search="iterative", iterative_step=1e-4, budget_s=0.05))
    assert res.status == Status.BUDGET_EXCEEDED


def test_limits_too_tight_when_torque_at_rest_exceeds_limit() -> None:
    res = plan(problem(limits=Limits.from_robot(PHX, torque=np.full(3, 0.01))))
    assert res.status == Status.LIMITS_TOO_TIGHT
    assert res.details["bounds"]["binding"]["limit"] == "torque"


def test_min_norm_forces_closed_form_matches_pseudo_inverse(rng) -> None:
    feet = rng.normal(size=(5, 3)) * [0.2, 0.2, 0.02]
    com = rng.normal(size=(7, 3)) * 0.05
    f = foot_forces_min_norm(feet, com, 2.0)
    for k in range(7):
        rel = feet - com[k]
        A = np.zeros((6, 15))
        for i in range(5):
            A[:3, 3 * i : 3 * i + 3] = np.eye(3)
            x, y, z = rel[i]
            A[3:, 3 * i : 3 * i + 3] = [[0, -z, y], [z, 0, -x], [-y, x, 0]]
        b = np.array([0, 0, 2.0 * 9.80665, 0, 0, 0])
        np.testing.assert_allclose(f[k].ravel(), np.linalg.pinv(A) @ b, atol=1e-10)
