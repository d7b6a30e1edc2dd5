"""Refinement (``BackendOutput.refine``, docs/planning.md): a back-end hands plan() its output
with ``refine`` and reads the verifier's report of it in place of a dense check of its own.
plan() verifies every output the back-end gives, and the last one it lets stand is the answer;
toppra's rounds, driven by the reports, are the rounds its own measurement drives."""

from __future__ import annotations

from dataclasses import replace
from typing import ClassVar
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import get_preset
from planners.backends import toppra as tb
from planners.backends.kit import INF, report_ratios
from planners.backends.quintic import QuinticBackend
from planners.limits import Limits
from planners.options import BackendOptions
from planners.planning import (
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
    plan,
    register,
    unregister,
    verification_grid,
)
from planners.report import FeasibilityReport
from planners.trajectory import Trajectory
from planners.verify import verify

PHX = get_preset("phantomx")
E = np.radians([11.0, 7.0, -7.0])


class Stretching:
    """The quintic at its minimum T, then refined twice: each time 1.5 × longer, the last time
    into ``last`` (an output of its own, or None: the second stretch stands)."""

    info: ClassVar[BackendInfo] = BackendInfo(name="stretching", summary="test: refines twice")
    options: ClassVar[type[BackendOptions]] = BackendOptions
    seen: ClassVar[list[tuple[float, int, FeasibilityReport]]] = []
    last: ClassVar[BackendOutput | None] = None

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        Stretching.seen = []
        return self._at(problem, QuinticBackend().solve(problem, deadline).duration or 0.0)

    def _at(self, problem: PlanningProblem, T: float) -> BackendOutput:
        opt = problem.options.replace(duration=T)
        out = QuinticBackend().solve(replace(problem, options=opt), float("inf"))

        def refine(dense: Trajectory, report: FeasibilityReport, deadline: float):
            Stretching.seen.append((float(dense.t[-1]), dense.n, report))
            if len(Stretching.seen) == 1:
                return self._at(problem, 1.5 * T)
            return Stretching.last if len(Stretching.seen) == 2 else None

        return replace(out, refine=refine)


@pytest.fixture
def stretching():
    register("stretching", Stretching)
    yield Stretching
    unregister("stretching")
    Stretching.last = None


def test_plan_verifies_each_output_and_answers_with_the_one_that_stands(stretching) -> None:
    pr = PlanningProblem.create(PHX, E)
    T0 = plan(pr).duration
    res = plan(pr, "stretching")
    assert res.ok, res.message
    seen = stretching.seen
    assert [round(T / T0, 12) for T, _, _ in seen] == [1.0, 1.5]  # each output's own grid
    assert [n for _, n, _ in seen] == [len(verification_grid(T)) for T, _, _ in seen]
    assert res.duration == pytest.approx(1.5 * T0, rel=1e-12)
    assert res.trajectory is not None and res.trajectory.t[-1] == pytest.approx(1.5 * T0)
    # the answer's report is the one the back-end let stand, not the first
    assert res.report is seen[1][2] and res.report is not seen[0][2]
    assert res.details["verified_on"]["samples"] == seen[1][1]
    assert res.timings["verification"] > 0 and res.timings["backend"] > 0


def test_a_refinement_that_fails_is_the_answer_without_a_trajectory(stretching) -> None:
    stretching.last = BackendOutput(Status.BUDGET_EXCEEDED, None, "budget ran out refining")
    res = plan(PlanningProblem.create(PHX, E), "stretching")
    assert res.status == Status.BUDGET_EXCEEDED and res.message == "budget ran out refining"
    assert res.trajectory is None and res.report is None and res.motion is None
    assert len(stretching.seen) == 2


def test_report_ratios_are_the_rate_checks_worst_ratios() -> None:
    pr = PlanningProblem.create(PHX, E)
    res = plan(pr)
    rep = res.report
    assert rep is not None and rep["joint_jerk"].status == "skipped"  # no jerk limit
    got = report_ratios(rep)
    want = {
        "velocity": rep["joint_velocity"].worst.ratio,
        "acceleration": rep["joint_acceleration"].worst.ratio,
        "torque": rep["joint_torque"].worst.ratio,
        "torque_speed": rep["torque_speed"].worst.ratio,
    }
    assert got == want
    assert got["acceleration"] == pytest.approx(1.0, abs=1e-4)  # the quintic's binding limit
    # a NaN rate counts as INF; a jerk limit brings its class in
    traj = res.trajectory
    assert traj is not None
    qd = traj.qd.copy()
    qd[3, 1, 2] = np.nan
    lim = Limits.from_robot(PHX, jerk=np.full(3, 1e4))
    nan_rep = verify(PHX, pr.stance, replace(traj, qd=qd), lim)
    got = report_ratios(nan_rep)
    assert got["velocity"] == INF and got["jerk"] == nan_rep["joint_jerk"].worst.ratio


@pytest.fixture
def overshooting(monkeypatch) -> PlanningProblem:
    """A coarse grid and no pre-tightening: TOPP-RA's first profile overshoots between
    gridpoints, so its rounds tighten."""
    monkeypatch.setattr(tb, "PRE_TIGHTEN", 0.0)
    return PlanningProblem.create(PHX, E, gridpoints=40)


def test_toppra_rounds_on_the_reports_are_its_own_measurements_rounds(overshooting) -> None:
    """Time-optimal, the rounds read the verifier's reports; for a fixed duration the back-end
    measures them itself (:func:`profile_ratios`). Both see the same overshoots, tighten the
    same classes by the same factors and end at the same T."""
    refined = plan(overshooting, "toppra")
    assert refined.ok, refined.message
    T_opt = refined.details["T_optimal"]
    fixed_pr = replace(overshooting, options=overshooting.options.replace(duration=2 * T_opt))
    measured = plan(fixed_pr, "toppra")
    assert measured.ok, measured.message
    a, b = refined.details["round_log"], measured.details["round_log"]
    assert len(a) == len(b) >= 2 and a[0]["overshoot"]
    for ra, rb in zip(a, b, strict=True):
        assert ra["T"] == pytest.approx(rb["T"], rel=1e-9)
        assert ra["overshoot"].keys() == rb["overshoot"].keys()
        for k in ra["overshoot"]:
            assert ra["overshoot"][k] == pytest.approx(rb["overshoot"][k], rel=1e-9)
    assert refined.details["rounds"] == len(a)
    assert measured.details["T_optimal"] == pytest.approx(T_opt, rel=1e-9)
    assert refined.duration == pytest.approx(T_opt, rel=1e-12)
    assert refined.report is not None and refined.report.feasible


@settings(max_examples=20, deadline=None, derandomize=True)
@given(
    E=st.tuples(*[st.floats(-9.0, 9.0)] * 3),
    gridpoints=st.integers(16, 64),
)
def test_toppras_two_ways_of_measuring_agree_on_any_goal(E, gridpoints) -> None:
    """Over random goals and coarse grids (no pre-tightening, so rounds tighten): the rounds
    read from the verifier's reports and the rounds the back-end measures itself (the fixed
    duration of twice the optimum) give the same statuses, rounds and optimum."""
    with mock.patch.object(tb, "PRE_TIGHTEN", 0.0):
        pr = PlanningProblem.create(PHX, np.radians(E), gridpoints=gridpoints)
        refined = plan(pr, "toppra")
        T_opt = refined.details.get("T_optimal")
        if T_opt is None:  # no profile: a null move, or a goal out of reach on the way
            assert refined.status != Status.OK or refined.details.get("null_move")
            return
        fixed = replace(pr, options=pr.options.replace(duration=2.0 * T_opt))
        measured = plan(fixed, "toppra")
    assert refined.status == measured.status == Status.OK, (refined.message, measured.message)
    assert refined.report is not None and refined.report.feasible
    a, b = refined.details["round_log"], measured.details["round_log"]
    assert [bool(r["overshoot"]) for r in a] == [bool(r["overshoot"]) for r in b]
    assert [r["T"] for r in a] == pytest.approx([r["T"] for r in b], rel=1e-9)
    assert measured.details["T_optimal"] == pytest.approx(T_opt, rel=1e-9)


def test_auto_answers_with_toppras_refined_output(overshooting) -> None:
    res = plan(overshooting, "auto")
    assert res.ok and res.details["chosen"] == "toppra", res.message
    assert res.details["rounds"] >= 2 and not res.details["round_log"][-1]["overshoot"]
    assert res.duration == pytest.approx(plan(overshooting, "toppra").duration, rel=1e-12)


def _tight() -> PlanningProblem:
    """min_jerk in T = 0.40 s: rows at many nodes bind and the first optimum exceeds a limit
    between nodes, so the optimal back-end's rounds tighten."""
    return PlanningProblem.create(
        PHX, np.radians([4.0, 5.0, -6.0]), objective="min_jerk", duration=0.40, budget_s=60.0
    )


def test_optimal_tightens_on_the_report_of_each_round() -> None:
    res = plan(_tight(), "optimal")
    assert res.ok, res.message
    log = res.details["round_log"]
    assert len(log) == res.details["rounds"] >= 2
    assert log[0]["overshoot"] and not log[-1]["overshoot"]
    assert res.report is not None and res.report.feasible
    assert res.details["T"] == res.duration == pytest.approx(0.40, rel=1e-12)


def test_optimal_out_of_rounds_says_so_with_the_verifiers_reasons(monkeypatch) -> None:
    from planners.backends.optimal import backend as ob

    monkeypatch.setattr(ob, "MAX_ROUNDS", 1)
    res = plan(_tight(), "optimal")
    assert res.status == Status.INFEASIBLE and res.details["rounds"] == 1
    assert res.message.startswith("a limit was still exceeded after 1 tightening rounds; ")
    assert res.report is not None and not res.report.feasible
    assert res.details["round_log"][0]["overshoot"]
