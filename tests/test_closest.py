"""A goal out of reach along the path: the farthest feasible fraction σ* of the requested motion
(to 1e-4), the pose there and what stops it; with ``on_infeasible: "closest"`` the plan to that
pose, verified, saying so in ``details.reduced_goal``."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.errors import FieldError
from planners.planning import PlanningProblem, Status, plan
from planners.workspace import check_pose

PHX = get_preset("phantomx")
FAR = np.radians([4.0, 40.0, -6.0])  # leaves the workspace about a third of the way


def _feasible(euler: np.ndarray) -> bool:
    pr = PlanningProblem.create(PHX, euler)
    return not check_pose(PHX, pr.stance, PHX.default_body_position, euler, pr.limits).failures


@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig", "auto"])
def test_the_report_names_the_farthest_feasible_pose(backend: str) -> None:
    res = plan(PlanningProblem.create(PHX, FAR), backend)
    assert res.status == Status.INFEASIBLE
    v = res.details["violation"]
    assert v["constraint"] and v["leg"] and v["values"]
    frac = v["closest"]["fraction"]
    assert 0.1 < frac < 0.9 and frac == pytest.approx(v["fraction"] - 1e-4, abs=1e-12)
    np.testing.assert_allclose(v["closest"]["euler"], FAR * frac, rtol=1e-12)
    # σ* to 1e-4: feasible just inside, infeasible just past it
    assert _feasible(FAR * frac)
    assert not _feasible(FAR * (v["fraction"] + 1e-4))


@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig", "auto"])
def test_closest_plans_to_that_pose(backend: str) -> None:
    res = plan(PlanningProblem.create(PHX, FAR, on_infeasible="closest"), backend)
    assert res.ok, res.message
    assert res.report is not None and res.report.feasible
    red = res.details["reduced_goal"]
    assert red["stopped_by"]["constraint"] and red["stopped_by"]["values"]
    assert res.trajectory is not None
    np.testing.assert_allclose(res.trajectory.euler[-1], FAR * red["fraction"], atol=1e-12)
    assert "closest feasible pose" in res.message and f"{red['fraction']:.4f}" in res.message


def test_a_reachable_goal_is_untouched_and_a_bad_value_named() -> None:
    goal = np.radians([3.0, 6.0, -7.0])
    a = plan(PlanningProblem.create(PHX, goal, on_infeasible="closest"))
    b = plan(PlanningProblem.create(PHX, goal))
    assert a.ok and "reduced_goal" not in a.details and a.duration == b.duration
    with pytest.raises(FieldError) as e:
        PlanningProblem.create(PHX, goal, on_infeasible="nearest")
    assert e.value.loc == ("options", "on_infeasible") and "nearest" in e.value.msg


def test_the_api_takes_on_infeasible() -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    with TestClient(create_app(Settings(compute="thread"))) as api:
        body = {"goal": {"euler": FAR.tolist()}, "options": {"on_infeasible": "closest"}}
        r = api.post("/v1/plan", json={**body, "output": "none"})
        assert r.status_code == 200 and r.json()["status"] == "ok"
        assert 0 < r.json()["details"]["reduced_goal"]["fraction"] < 1
        r = api.post("/v1/plan", json={"goal": body["goal"], "options": {"on_infeasible": "x"}})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "on_infeasible"


def test_optimal_reduces_a_goal_outside_the_workspace_along_the_requested_motion() -> None:
    """The free pose needs no straight path, but a goal outside Q_N has no motion to it: the
    closest pose is where the straight path first leaves Q_N, the goal's own failures kept."""
    res = plan(PlanningProblem.create(PHX, FAR, budget_s=20), "optimal")
    assert res.status == Status.INFEASIBLE
    v = res.details["violation"]
    assert v["at"] == "goal" and v["at_goal"]["failures"] and v["constraint"] and v["leg"]
    frac = v["closest"]["fraction"]
    assert frac == pytest.approx(v["fraction"] - 1e-4, abs=1e-12)
    assert _feasible(FAR * frac) and not _feasible(FAR * (v["fraction"] + 1e-4))
    reduced = plan(
        PlanningProblem.create(PHX, FAR, budget_s=20, on_infeasible="closest"), "optimal"
    )
    assert reduced.ok and reduced.report is not None and reduced.report.feasible, reduced.message
    assert reduced.details["reduced_goal"]["fraction"] == frac
    assert reduced.trajectory is not None
    np.testing.assert_allclose(reduced.trajectory.euler[-1], FAR * frac, atol=1e-7)
