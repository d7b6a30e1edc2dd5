"""The verdict does not depend on the output dt; the sample cap is decided before sampling;
output defects of the first-use review (step to an unreachable goal, Euler wrap, messages)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from planners import get_preset
from planners.limits import Limits
from planners.planning import (
    PlanningProblem,
    SampleCapError,
    Status,
    output_grid,
    output_sample_count,
    plan,
    verification_grid,
)
from planners.verify import verify

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])


@pytest.mark.parametrize("dt", [0.2, 0.1, 0.01, 0.001])
def test_verdict_does_not_depend_on_the_output_dt(dt) -> None:
    res = plan(PlanningProblem.create(PHX, G, dt=dt))
    assert res.status == Status.OK, res.message
    T = res.details["T"]
    assert res.trajectory.t[-1] == T and res.trajectory.n == output_sample_count(T, dt)
    assert res.details["verified_on"]["samples"] == len(verification_grid(T))
    assert res.report["consistency"].n_samples == len(verification_grid(T))


def test_output_samples_are_exact_samples_of_the_verified_trajectory() -> None:
    coarse = plan(PlanningProblem.create(PHX, G, dt=0.05))
    fine = plan(PlanningProblem.create(PHX, G, dt=0.0005))
    assert coarse.details["T"] == fine.details["T"]
    # every coarse sample time is (to round-off) one of the fine times: same values there
    idx = np.searchsorted(fine.trajectory.t, coarse.trajectory.t - 1e-12)
    close = np.abs(fine.trajectory.t[idx] - coarse.trajectory.t) < 1e-12
    assert close.sum() >= 2
    np.testing.assert_allclose(
        fine.trajectory.q[idx[close]], coarse.trajectory.q[close], atol=1e-13
    )
    np.testing.assert_allclose(
        fine.trajectory.qd[idx[close]], coarse.trajectory.qd[close], atol=1e-12
    )


def test_verification_grid_rule() -> None:
    assert len(verification_grid(0.05)) == 201  # ≥ 200 intervals
    assert len(verification_grid(0.39)) == 391  # ≤ 1 ms
    g = verification_grid(0.3905)
    assert np.diff(g).max() <= 1e-3 + 1e-15 and len(g) == 392
    assert len(verification_grid(100.0)) == 20_001  # bounded
    assert output_sample_count(1.0, 0.1) == 11 == len(output_grid(1.0, 0.1))
    assert output_sample_count(1.0, 0.3) == 5  # period ≤ dt
    assert output_sample_count(1e-9, 0.1) == 2  # both ends


def test_sample_cap_is_decided_before_sampling() -> None:
    # a minimal T of ~ 1000 s at dt 1e-4 would be 1e7 samples: refused at once, nothing allocated
    lim = Limits.from_robot(PHX, acceleration=np.full(3, 4e-6))
    pr = PlanningProblem.create(PHX, G, limits=lim, dt=1e-4, max_samples=200_000)
    t0 = time.perf_counter()
    with pytest.raises(SampleCapError, match=r"options\.dt: .* over the cap of 200000") as e:
        plan(pr)
    assert time.perf_counter() - t0 < 5.0  # not a timing assertion on speed: it did not hang
    assert e.value.n_samples > 10**6 and e.value.cap == 200_000
    # the report alone needs no output samples
    res = plan(PlanningProblem.create(PHX, G, limits=lim, dt=1e-4, sample_output=False))
    assert res.status == Status.OK and res.trajectory.n == len(verification_grid(res.details["T"]))
    # slower still (~ 3e5 s): past the longest transition planned, limits_too_tight, not a cap
    lim = Limits.from_robot(PHX, acceleration=np.full(3, 1e-12))
    res = plan(PlanningProblem.create(PHX, G, limits=lim, dt=1e-4, max_samples=200_000))
    assert res.status == Status.LIMITS_TOO_TIGHT and "acceleration limit of" in res.message


def test_step_to_an_unreachable_goal_is_a_status() -> None:
    pr = PlanningProblem.create(PHX, [0, 0, 0], goal_position=[0, 0, 0.3])
    res = plan(pr, "step")
    assert res.status == Status.INFEASIBLE
    assert res.report["reachability"].status == "failed"
    assert res.details["max_velocity_jump"] is None


def test_euler_stays_continuous_through_yaw_pi() -> None:
    from planners import Stance
    from planners.planning import BodyState
    from planners.rotations import euler_to_matrix

    p0 = PHX.default_body_position
    start = BodyState(position=p0, euler=np.array([3.1, 0.0, 0.0]))
    base = Stance.default(PHX)
    feet = p0 + (base.feet_world - p0) @ euler_to_matrix(np.array([3.15, 0, 0])).T
    stance = Stance(base.support, feet)  # the robot stands turned about half a turn
    for kind in ("euler", "geodesic"):
        pr = PlanningProblem.create(
            PHX, [3.2, 0.0, 0.0], start=start, stance=stance, path=kind, dt=0.01
        )
        res = plan(pr)
        assert res.status == Status.OK, res.message
        psi = res.trajectory.euler[:, 0]
        assert np.abs(np.diff(psi)).max() < 0.02, kind
        assert psi[0] == 3.1 and psi[-1] == pytest.approx(3.2, abs=1e-12), kind
        assert res.trajectory.euler[-1, 0] == 3.2 or kind == "geodesic"


def test_null_move_with_a_fixed_duration_is_a_hold() -> None:
    res = plan(PlanningProblem.create(PHX, [0, 0, 0], duration=0.01))
    assert res.status == Status.OK, res.message
    res = plan(PlanningProblem.create(PHX, [0, 0, 0]))
    assert res.status == Status.OK and res.details["bounds"]["null_move"]


def test_messages_name_the_limit_with_plain_numbers() -> None:
    res = plan(PlanningProblem.create(PHX, G, duration=0.05))
    assert res.status == Status.INFEASIBLE
    assert "np.float64" not in res.message and "None" not in res.message
    assert "limit of" in res.message and "." in res.message.split("limit of ")[1][:8]
    # a min_duration floor binds: the message says so without a joint
    res = plan(PlanningProblem.create(PHX, G, min_duration=2.0, duration=1.0))
    assert "set by min_duration" in res.message and "of None" not in res.message
    with pytest.raises(ValueError, match=r"limits\.velocity\.femur: must be > 0, got -1\.0$"):
        Limits.from_robot(PHX, velocity=np.array([1.0, -1.0, 1.0]))
    q_min = PHX.q_min.copy()
    q_min[2, 1] = 5.0
    with pytest.raises(ValueError, match=r"leg RR, joint femur"):
        Limits.from_robot(PHX, q_min=q_min)


def test_verify_accepts_the_dense_grid_of_a_coarse_plan() -> None:
    # like the plan the review found: T ≈ 0.46 s, dt 0.2 → 4 output samples, yet feasible
    E = np.radians([11.0, 7.0, -7.0])
    res = plan(PlanningProblem.create(PHX, E, dt=0.2))
    assert res.status == Status.OK and res.trajectory.n == 4
    # verifying the 4 coarse samples alone would fail consistency: the reason for the rule
    coarse = verify(PHX, PlanningProblem.create(PHX, E).stance, res.trajectory)
    assert not coarse["consistency"].passed


def test_a_tiny_motion_takes_at_least_a_millisecond() -> None:
    res = plan(PlanningProblem.create(PHX, [1e-150, 0, 0]))
    assert res.status == Status.OK and res.details["T"] == pytest.approx(1e-3)
    res = plan(PlanningProblem.create(PHX, [1e-9, 0, 0]))
    assert res.status == Status.OK, res.message


def test_an_unstable_path_names_the_margin_and_the_threshold() -> None:
    from planners import Stance

    stance = Stance.default(PHX, ["RF", "RR", "LM"])
    lim = Limits.from_robot(PHX, min_stability_margin=0.08)
    goal = PHX.default_body_position + [0.0, 0.05, 0.0]
    res = plan(
        PlanningProblem.create(PHX, [0, 0, 0], goal_position=goal, stance=stance, limits=lim)
    )
    assert res.status == Status.INFEASIBLE
    assert "stability (stability)" not in res.message
    assert "static stability margin 80.0 mm is below the minimum 80.0 mm" in res.message
    v = res.details["violation"]
    assert v["constraint"] == "stability" and 0 < v["fraction"] < 1
