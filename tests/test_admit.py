"""Limits too tight, and what would admit the request: for a fixed T below the minimum, the
scale of each limit class that admits it (and planning with those limits then succeeds); for
a torque over its limit even at rest, the torque limits that admit the goal."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.limits import Limits
from planners.planning import PlanningProblem, Status, plan

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])


def test_a_short_fixed_T_says_how_much_each_limit_must_grow_and_that_suffices() -> None:
    res = plan(PlanningProblem.create(PHX, G, duration=0.2))
    assert res.status == Status.INFEASIBLE
    info = res.details["limit_scales"]
    assert info["T"] == 0.2 and info["not_relieved_by_limits"] == []
    scales = info["scales"]
    T_min = res.details["min_feasible_T"]
    # the quintic is a time scaling: accelerations grow as (T_min / T)²
    assert scales["acceleration"] == pytest.approx((T_min / 0.2) ** 2, rel=1e-3)
    assert "acceleration ×" in res.message
    base = Limits.from_robot(PHX)
    grown = {
        name: getattr(base, name) * scales.get(name, 1.0) * (1 + 1e-6)
        for name in ("velocity", "acceleration", "jerk", "torque", "tau_stall")
    }
    again = plan(
        PlanningProblem.create(PHX, G, duration=0.2, limits=Limits.from_robot(PHX, **grown))
    )
    assert again.ok, again.message
    # and each scale is needed: a little less fails again
    for name, k in scales.items():
        less = {**grown, name: getattr(base, name) * k * (1 - 1e-3)}
        short = PlanningProblem.create(PHX, G, duration=0.2, limits=Limits.from_robot(PHX, **less))
        assert not plan(short).ok, name


def test_a_torque_over_its_limit_at_rest_names_the_limits_that_admit_the_goal() -> None:
    lim = Limits.from_robot(PHX, torque=np.full(3, 0.1))
    res = plan(PlanningProblem.create(PHX, G, limits=lim))
    assert res.status == Status.LIMITS_TOO_TIGHT
    admit = res.details["bounds"]["torque_at_rest"]["admitting_nm"]
    assert admit and all(v >= 0.1 for v in admit.values())
    assert "would admit it" in res.message
    raised = np.array([admit.get(j, 0.1) * 1.05 for j in ("coxa", "femur", "tibia")])
    ok = plan(PlanningProblem.create(PHX, G, limits=Limits.from_robot(PHX, torque=raised)))
    assert ok.ok, ok.message
    lower = raised.copy()
    lower[1] = admit["femur"] * 0.98  # below the femur's quasi-static peak: no T helps
    tight = plan(PlanningProblem.create(PHX, G, limits=Limits.from_robot(PHX, torque=lower)))
    assert tight.status == Status.LIMITS_TOO_TIGHT


def test_toppra_squeezes_its_optimal_profile_into_a_short_T_and_says_what_it_needs() -> None:
    res = plan(PlanningProblem.create(PHX, G, duration=0.2), "toppra")
    assert res.status == Status.INFEASIBLE and res.trajectory is not None
    assert res.trajectory.t[-1] == 0.2
    scales = res.details["limit_scales"]["scales"]
    T_opt = res.details["min_feasible_T"]
    assert scales["acceleration"] == pytest.approx((T_opt / 0.2) ** 2, rel=1e-3)
    base = Limits.from_robot(PHX)
    # toppra starts 2e-5 inside every limit: grow by a little more than that
    grown = {n: getattr(base, n) * scales.get(n, 1.0) * (1 + 1e-4) for n in scales}
    again = plan(
        PlanningProblem.create(PHX, G, duration=0.2, limits=Limits.from_robot(PHX, **grown)),
        "toppra",
    )
    assert again.ok, again.message


def _grown(scales: dict[str, float], factor: float, jerk_base: np.ndarray | None = None) -> dict:
    base = Limits.from_robot(PHX)
    out = {n: getattr(base, n) * scales.get(n, 1.0) * factor for n in LIMIT_CLASSES}
    if jerk_base is not None:  # a defaulted jerk limit: the scale is of that default
        out["jerk"] = jerk_base * scales.get("jerk", 1.0) * factor
    return out


LIMIT_CLASSES = ("velocity", "acceleration", "jerk", "torque", "tau_stall")


def test_ruckig_from_rest_squeezes_its_minimum_and_names_its_own_jerk_limit() -> None:
    from planners.backends.ruckig import DEFAULT_JERK_RAMP_S

    res = plan(PlanningProblem.create(PHX, G, duration=0.2), "ruckig")
    assert res.status == Status.INFEASIBLE and res.trajectory is not None
    assert res.trajectory.t[-1] == 0.2
    info = res.details["limit_scales"]
    k = res.details["min_feasible_T"] / 0.2
    scales = info["scales"]
    assert scales["jerk"] > k**2 and "default" in info["bases"]["jerk"]  # jerks grow as k³
    jerk_default = Limits.from_robot(PHX).acceleration / DEFAULT_JERK_RAMP_S
    again = PlanningProblem.create(
        PHX, G, duration=0.2, limits=Limits.from_robot(PHX, **_grown(scales, 1.0, jerk_default))
    )
    assert plan(again, "ruckig").ok
    less = PlanningProblem.create(
        PHX, G, duration=0.2, limits=Limits.from_robot(PHX, **_grown(scales, 0.97, jerk_default))
    )
    assert not plan(less, "ruckig").ok


@pytest.mark.parametrize("objective", ["min_jerk", "min_energy"])
def test_optimal_below_its_bound_gives_the_scales_that_admit_the_quintic_at_T(objective) -> None:
    res = plan(PlanningProblem.create(PHX, G, duration=0.2, objective=objective), "optimal")
    assert res.status == Status.INFEASIBLE and "rest to rest" in res.message
    info = res.details["limit_scales"]
    assert "quintic" in info["basis"] and info["scales"]
    grown = Limits.from_robot(PHX, **_grown(info["scales"], 1 + 1e-6))
    again = PlanningProblem.create(
        PHX, G, duration=0.2, objective=objective, limits=grown, budget_s=30
    )
    res2 = plan(again, "optimal")
    assert res2.ok and res2.trajectory is not None, res2.message
    assert res2.trajectory.t[-1] == pytest.approx(0.2, abs=1e-12)


def test_auto_says_what_would_admit_a_short_T_from_its_first_candidate() -> None:
    res = plan(PlanningProblem.create(PHX, G, duration=0.2), "auto")
    assert res.status == Status.INFEASIBLE and res.details["of"] == "toppra"
    assert [a["backend"] for a in res.details["attempts"]] == ["toppra", "quintic", "ruckig"]
    direct = plan(PlanningProblem.create(PHX, G, duration=0.2), "toppra")
    assert res.details["limit_scales"] == direct.details["limit_scales"]
