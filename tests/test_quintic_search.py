"""The quintic's searches at their edges: the retargeting bisection's precision and deadline
(a fake clock makes the deadline exact), the iterative search's start at min_duration, and the
general quintic's six boundary conditions."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from planners import get_preset
from planners.backends import quintic
from planners.backends.quintic import general_quintic
from planners.planning import BodyState, PlanningProblem, Status, plan, verification_grid
from planners.verify import verify

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
START = BodyState(
    position=PHX.default_body_position,
    euler=np.radians([1.0, 2.0, -1.0]),
    velocity=np.array([0.0, 0.01, -0.005]),
    omega=np.array([0.05, -0.1, 0.08]),
)


def _moving(**kw) -> PlanningProblem:
    return PlanningProblem.create(PHX, G, start=START, **kw)


def _feasible(pr: PlanningProblem, T: float) -> bool:
    t = verification_grid(T)
    return verify(PHX, pr.stance, quintic._retarget_trajectory(pr, T, t), pr.limits).feasible


def test_the_retargeting_bisection_finds_the_edge_to_its_tolerance() -> None:
    pr = _moving()
    out = quintic._retarget(pr, float("inf"))
    T = out.details["T"]
    assert out.status == Status.OK and out.details["t_search"] == "scan+bisection"
    assert _feasible(pr, T)
    assert not _feasible(pr, T * (1 - 3e-4))  # within the bisection's 1e-4 relative width
    assert out.details["evaluations"] > 5  # the scan alone would stop at a 25 % step


class _Clock:
    """perf_counter that advances 1 s per call: the n-th check of the deadline is at n s."""

    def __init__(self) -> None:
        self.count = itertools.count()

    def __call__(self) -> float:
        return float(next(self.count))


def test_the_retargeting_search_honours_its_deadline(monkeypatch) -> None:
    pr = _moving()
    full = quintic._retarget(pr, float("inf"))
    n_full = full.details["evaluations"]
    clock = _Clock()
    monkeypatch.setattr(quintic.time, "perf_counter", clock)
    # the scan checks the clock once per evaluation; stop the bisection after 2 of its steps
    scan = 1 + round(math.log(full.details["T"] / 0.02) / math.log(1.25))
    cut = quintic._retarget(pr, scan + 1.5)
    assert cut.status == Status.OK
    assert cut.details["evaluations"] < n_full
    assert cut.details["T"] >= full.details["T"]  # a feasible but longer T: the upper bracket
    assert _feasible(pr, cut.details["T"])
    clock2 = _Clock()
    monkeypatch.setattr(quintic.time, "perf_counter", clock2)
    out = quintic._retarget(pr, 0.5)  # past before the first evaluation
    assert out.status == Status.BUDGET_EXCEEDED and out.motion is None


def test_iterative_search_starts_at_min_duration_on_its_step_grid() -> None:
    pr = PlanningProblem.create(
        PHX, G, t_search="iterative", iterative_step=0.05, min_duration=0.62
    )
    res = plan(pr, "quintic")
    assert res.status == Status.OK
    assert res.details["T"] == pytest.approx(0.65)  # ceil(0.62 / 0.05) × 0.05: rates pass there
    assert res.details["iterations"] == 1
    pr = PlanningProblem.create(PHX, G, t_search="iterative", iterative_step=0.05, min_duration=0.6)
    assert plan(pr, "quintic").details["T"] == pytest.approx(0.6)


@pytest.mark.parametrize("seed", range(5))
def test_general_quintic_meets_its_six_boundary_conditions(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x0, v0, a0, x1 = (rng.normal(size=3) for _ in range(4))
    T = float(rng.uniform(0.2, 3.0))
    t = np.array([0.0, T])
    x, xd, xdd = general_quintic(x0, v0, a0, x1, T, t)
    np.testing.assert_allclose(x, [x0, x1], atol=1e-12)
    np.testing.assert_allclose(xd, [v0, np.zeros(3)], atol=1e-12)
    np.testing.assert_allclose(xdd, [a0, np.zeros(3)], atol=1e-11)
    # and its derivatives are those of its position (finite differences mid-way)
    h = 1e-5
    tm = np.array([0.4 * T - h, 0.4 * T, 0.4 * T + h])
    x, xd, xdd = general_quintic(x0, v0, a0, x1, T, tm)
    np.testing.assert_allclose(xd[1], (x[2] - x[0]) / (2 * h), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(xdd[1], (xd[2] - xd[0]) / (2 * h), rtol=1e-6, atol=1e-6)


def test_iterative_search_with_a_jerk_limit_agrees_with_the_closed_form() -> None:
    from planners.limits import Limits

    lim = Limits.from_robot(PHX, jerk=np.full(3, 150.0))
    T_cf = plan(PlanningProblem.create(PHX, G, limits=lim)).details["T"]
    res = plan(
        PlanningProblem.create(PHX, G, limits=lim, t_search="iterative", iterative_step=0.01)
    )
    assert res.status == Status.OK
    assert T_cf - 1e-9 <= res.details["T"] < T_cf + 0.01 + 1e-9


def test_a_stall_torque_below_the_torque_at_rest_is_too_tight() -> None:
    """The torque-speed line at q̇ = 0 is τ_stall: under the static torque, no T helps, even
    with a generous torque limit."""
    from planners.limits import Limits

    lim = Limits.from_robot(PHX, torque=np.full(3, 50.0), tau_stall=np.full(3, 0.05))
    res = plan(PlanningProblem.create(PHX, G, limits=lim))
    assert res.status == Status.LIMITS_TOO_TIGHT
    r = res.details["bounds"]["torque_at_rest"]
    assert r["limit_nm"] == pytest.approx(0.05) and abs(r["value_nm"]) > 0.05
