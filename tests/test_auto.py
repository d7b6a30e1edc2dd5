"""The ``auto`` back-end: its portfolio's order follows the request, the first verified ``ok`` is
returned with every attempt, and with none the answer names each back-end's reason."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.backends.auto import portfolio
from planners.limits import Limits
from planners.planning import BodyState, PlanningProblem, Status, plan

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])


def test_from_rest_it_is_toppras_time_optimal_plan() -> None:
    pr = PlanningProblem.create(PHX, G)
    res = plan(pr, "auto")
    assert res.ok and res.report is not None and res.report.feasible
    assert res.details["chosen"] == "toppra"
    assert [a["backend"] for a in res.details["attempts"]] == ["toppra"]
    assert res.details["attempts"][0]["status"] == "ok"
    assert res.duration == pytest.approx(plan(pr, "toppra").duration, rel=1e-12)
    assert res.backend == "auto"


def test_a_jerk_limit_leaves_toppra_out() -> None:
    lim = Limits.from_robot(PHX, jerk=np.full(3, 2e3))
    pr = PlanningProblem.create(PHX, G, limits=lim)
    assert portfolio(pr) == ["quintic", "ruckig"]
    res = plan(pr, "auto")
    assert res.ok and res.details["chosen"] == "quintic"
    assert res.report is not None and res.report["joint_jerk"].passed


def test_a_moving_start_tries_ruckig_first() -> None:
    start = BodyState(
        position=PHX.default_body_position, euler=np.zeros(3), omega=np.array([0.0, 0.3, 0.1])
    )
    pr = PlanningProblem.create(PHX, G, start=start)
    assert portfolio(pr)[0] == "ruckig"
    res = plan(pr, "auto")
    assert res.ok and res.details["chosen"] == "ruckig", res.message


def test_the_geodesic_path_leaves_ruckig_out() -> None:
    pr = PlanningProblem.create(PHX, G, path="geodesic")
    assert portfolio(pr) == ["toppra", "quintic"]


def test_with_no_plan_every_reason_is_given() -> None:
    pr = PlanningProblem.create(PHX, np.radians([0.0, 40.0, 0.0]))  # the path leaves Q_N
    res = plan(pr, "auto")
    assert res.status == Status.INFEASIBLE and res.trajectory is None
    attempts = res.details["attempts"]
    assert [a["backend"] for a in attempts] == ["toppra", "quintic", "ruckig"]
    assert all(a["status"] == "infeasible" and a["reason"] for a in attempts)
    for a in attempts:
        assert f"{a['backend']}: infeasible" in res.message
    assert all(a["seconds"] >= 0 for a in attempts)
