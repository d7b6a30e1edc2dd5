"""Back-end ``ruckig`` with the real ruckig library, and retargeting from a running plan."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import get_preset
from planners.limits import Limits
from planners.planning import BodyState, PlanningProblem, Status, plan

PHX = get_preset("phantomx")
E_BENCH = np.radians([11.0, 7.0, -7.0])


def check(res) -> None:
    assert res.status == Status.OK, res.message
    assert res.report.feasible, res.report.summary()


@pytest.mark.parametrize(
    ("name", "E", "dp"),
    [
        ("phantomx", [11, 7, -7], [0, 0, 0]),
        ("pxmark4", [5, -4, 3], [0.0, 0.01, -0.005]),
        ("phantomx", [-6, 4, 5], [0.01, 0.0, 0.0]),
    ],
)
def test_rest_to_rest_is_verified_and_no_faster_than_the_jerk_free_optimum(name, E, dp) -> None:
    robot = get_preset(name)
    pr = PlanningProblem.create(
        robot, np.radians(E), goal_position=robot.default_body_position + dp
    )
    res = plan(pr, "ruckig")
    check(res)
    toppra = plan(pr, "toppra")
    assert res.details["T"] >= toppra.details["T"] * (1 - 1e-6)  # jerk limits only add time
    assert res.details["synchronization"] == "phase"
    # phase synchronisation: the same straight Euler path as the other back-ends
    E_t = res.trajectory.euler
    frac = (E_t - E_t[0]) / (E_t[-1] - E_t[0] + 1e-300)
    np.testing.assert_allclose(frac, frac[:, :1].repeat(3, axis=1), atol=1e-9)
    # the binding joint limit is used nearly to the full (the scaling rounds)
    used = max(res.report[c].worst.ratio for c in ("joint_velocity", "joint_acceleration"))
    assert 0.9 < used <= 1.0
    # a round with room everywhere scales up to the middle of the band the search stops in
    rounds = res.details["round_log"]
    first, second = (max(r["ratios"].values()) for r in rounds[:2])
    assert first < 0.98 and 0.98 <= second <= 1.0 and len(rounds) == 2


def test_default_jerk_limit_is_said_and_a_given_one_applies() -> None:
    res = plan(PlanningProblem.create(PHX, E_BENCH), "ruckig")
    check(res)
    assert "default" in res.details["jerk_limit"]["source"]
    assert res.details["jerk_limit"]["rad_s3"] == [400.0, 400.0, 400.0]
    lim = Limits.from_robot(PHX, jerk=np.full(3, 150.0))
    tight = plan(PlanningProblem.create(PHX, E_BENCH, limits=lim), "ruckig")
    check(tight)
    assert tight.report["joint_jerk"].status == "passed"
    assert tight.report["joint_jerk"].worst.ratio > 0.8
    assert tight.details["T"] > res.details["T"]


def seeded_moving_starts(n: int):
    rng = np.random.default_rng(7)
    for _ in range(n):
        yield BodyState(
            position=PHX.default_body_position + rng.uniform(-0.003, 0.003, 3),
            euler=rng.uniform(-0.05, 0.05, 3),
            velocity=rng.uniform(-0.02, 0.02, 3),
            acceleration=rng.uniform(-0.1, 0.1, 3),
            omega=rng.uniform(-0.3, 0.3, 3),
            omega_dot=rng.uniform(-1.0, 1.0, 3),
        )


@pytest.mark.parametrize("backend", ["ruckig", "quintic"])
def test_retarget_from_a_running_plan_is_continuous(backend) -> None:
    first = plan(PlanningProblem.create(PHX, E_BENCH, dt=0.005), "quintic")
    check(first)
    t_r = 0.2
    state = first.state_at(t_r)
    assert np.linalg.norm(state.omega) > 0.1  # really moving
    at = first.motion(np.array([t_r]))
    new_goal = np.radians([-4.0, 3.0, 5.0])
    second = plan(PlanningProblem.create(PHX, new_goal, start=state, dt=0.005), backend)
    check(second)
    tr = second.trajectory
    assert np.abs(tr.q[0] - at.q[0]).max() <= 1e-9
    assert np.abs(tr.qd[0] - at.qd[0]).max() <= 1e-8
    assert np.abs(tr.qdd[0] - at.qdd[0]).max() <= 1e-6
    if backend == "ruckig":
        assert second.details["synchronization"] == "time"


@pytest.mark.parametrize("start", list(seeded_moving_starts(6)))
def test_random_moving_starts_pass_or_say_why(start) -> None:
    res = plan(PlanningProblem.create(PHX, np.radians([4.0, -3.0, 5.0]), start=start), "ruckig")
    assert res.status in (Status.OK, Status.INFEASIBLE), res.message
    if res.status == Status.OK:
        tr = res.trajectory
        np.testing.assert_allclose(tr.omega[0], start.omega, atol=1e-9)
        np.testing.assert_allclose(tr.velocity[0], start.velocity, atol=1e-12)
        np.testing.assert_allclose(tr.omega_dot[0], start.omega_dot, atol=1e-9)
    else:
        assert res.report.failed and res.report.first_failure.worst.leg is not None


def test_statuses_for_zero_tiny_outside_and_contradicting() -> None:
    res = plan(PlanningProblem.create(PHX, [0, 0, 0]), "ruckig")
    assert res.status == Status.OK and res.details["null_move"]
    res = plan(PlanningProblem.create(PHX, [1e-9, 0, 0]), "ruckig")
    assert res.status == Status.OK, res.message
    assert res.details["T"] == pytest.approx(1e-3)  # the 1 ms floor, as the other back-ends
    outside = BodyState(
        position=PHX.default_body_position + [0, 0, 0.2],
        euler=np.zeros(3),
        velocity=np.array([0.0, 0.0, -0.01]),
    )
    res = plan(PlanningProblem.create(PHX, [0, 0, 0], start=outside), "ruckig")
    assert res.status == Status.INFEASIBLE and res.report["reachability"].status == "failed"
    assert res.report["reachability"].first_failure_time == 0.0
    # a fixed duration shorter than the jerk-limited minimum
    res = plan(PlanningProblem.create(PHX, E_BENCH, duration=0.05), "ruckig")
    assert res.status == Status.INFEASIBLE and res.details["min_feasible_T"] > 0.05
    ok = plan(PlanningProblem.create(PHX, E_BENCH, duration=1.0), "ruckig")
    check(ok)
    assert ok.details["T"] == pytest.approx(1.0)


def test_ruckig_makes_no_network_call(monkeypatch) -> None:
    calls = []

    def refuse(self, address):  # any socket connection at all
        calls.append(address)
        raise OSError("network use is not allowed in this test")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket.socket, "connect_ex", refuse)
    monkeypatch.setattr(socket, "create_connection", lambda *a, **k: refuse(None, a))
    start = next(seeded_moving_starts(1))
    res = plan(PlanningProblem.create(PHX, E_BENCH, start=start), "ruckig")
    assert res.status in (Status.OK, Status.INFEASIBLE) and calls == []


def test_state_at_past_the_end_and_bad_times() -> None:
    res = plan(PlanningProblem.create(PHX, E_BENCH), "ruckig")
    end = res.state_at(10.0)
    assert end.at_rest and np.allclose(end.euler, E_BENCH)
    with pytest.raises(ValueError, match="t: must be"):
        res.state_at(-1.0)
    step = plan(PlanningProblem.create(PHX, E_BENCH), "step")  # a baseline: samples only
    with pytest.raises(ValueError, match="no planned motion"):
        step.state_at(0.1)
    start = res.state_at(0.0)
    assert start.at_rest and np.allclose(start.euler, 0.0)
    mid = res.state_at(0.5 * res.details["T"])
    assert not mid.at_rest and np.linalg.norm(mid.omega) > 0.1


@pytest.mark.parametrize(
    ("name", "E", "dp"),
    [("phantomx", [11, 7, -7], [0, 0, 0]), ("pxmark4", [5, -4, 3], [0.0, 0.01, -0.005])],
)
def test_the_path_table_reads_the_rates_the_joint_pass_computes(name, E, dp) -> None:
    """From rest the rounds read q̇, q̈, q⃛ and τ from the straight path's table: on the verifier's
    grid they agree with the exact joint pass of the same profile (to 3e-4 of the largest; the
    jerk with the central difference in time of the exact q̈, away from the phase boundaries, to
    5e-4), and the chosen profile is checked densely once, within every limit."""
    import time

    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.profile import Motion
    from planners.backends.ruckig.shares import dense_ratios, table_ratios
    from planners.backends.ruckig.table import PathTable
    from planners.planning import get_backend, verification_grid, verified

    robot = get_preset(name)
    pr = PlanningProblem.create(
        robot, np.radians(E), goal_position=robot.default_body_position + dp
    )
    out = get_backend("ruckig").solve(pr, time.perf_counter() + 10)
    assert "dense_check" not in out.details and out.refine is not None  # the verifier checks it
    out, _, report = verified(pr, out, time.perf_counter() + 10)
    assert out.status == Status.OK and max(out.details["dense_check"].values()) <= 1.0
    assert out.details["dense_check"]["velocity"] == report["joint_velocity"].worst.ratio
    assert 0.0 < out.details["dense_check"]["jerk"] <= 1.0  # against its own default limit
    ends = PostureEnds.of(pr)
    table = PathTable.of(pr, ends)
    profile = out.motion.profile
    t = verification_grid(profile.duration)
    on = table.line(profile, t)
    assert on is not None  # from rest: on the straight line
    qd, qdd, qddd, tau, _ = table.rates_at(*on)
    motion = Motion(pr, profile, ends.d)
    exact = motion.mapped(t).trajectory
    from planners.metrics import trajectory_torques

    for got, want in (
        (qd, exact.qd),
        (qdd, exact.qdd),
        (tau, trajectory_torques(robot, pr.stance, exact)),
    ):
        assert np.abs(got - want).max() <= 3e-4 * np.abs(want).max()
    h = 1e-6  # s: the jerk is constant within a phase in posture space, smooth in joint space
    jerk = (motion.mapped(t + h).trajectory.qdd - motion.mapped(t - h).trajectory.qdd) / (2 * h)
    inside = np.abs(t[:, None] - profile.t0[0][None, :]).min(axis=1) > 3 * h
    assert inside.sum() > 0.9 * len(t)
    want = jerk[inside]
    assert np.abs(qddd[inside] - want).max() <= 5e-4 * np.abs(want).max()
    # a round's shares, on its coarse grid with the exact jerk, against the dense joint pass's
    # (the verifier's numerical jerk): within 1 %, well inside the band the rounds stop in
    a, b = table_ratios(table, pr, profile, ends.d), dense_ratios(pr, profile, ends.d)
    assert a.keys() == b.keys() and all(abs(a[k] - b[k]) <= 1e-2 * b[k] for k in a)


def test_a_moving_start_is_mapped_on_the_coarse_grid_then_checked_densely() -> None:
    """From a moving start each round is a joint pass on the coarse grid (the jerk a central
    difference of the exact q̈): its shares agree with the dense pass's to 1 %, and the chosen
    profile is checked by the verifier's report, within every limit."""
    import time

    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.shares import coarse_ratios, dense_ratios
    from planners.planning import get_backend

    first = plan(PlanningProblem.create(PHX, E_BENCH), "quintic")
    pr = PlanningProblem.create(PHX, np.radians([-4.0, 3.0, 5.0]), start=first.state_at(0.2))
    res = plan(pr, "ruckig")
    check(res)
    assert res.details["synchronization"] == "time" and "coarse_rounds" not in res.details
    assert 0.97 <= max(res.details["dense_check"].values()) <= 1.0
    out = get_backend("ruckig").solve(pr, time.perf_counter() + 10)
    d = PostureEnds.of(pr).d
    a, b = coarse_ratios(pr, out.motion.profile, d), dense_ratios(pr, out.motion.profile, d)
    assert a.keys() == b.keys() and all(abs(a[k] - b[k]) <= 1e-2 * b[k] for k in a)


def test_a_coarse_round_that_underestimates_a_moving_start_is_caught(monkeypatch) -> None:
    """Should the coarse rounds read a moving start's rates too low, the dense check finds the
    limit broken and the rounds run again densely: the plan is within every limit."""
    from planners.backends.ruckig import backend as rb

    honest = rb.coarse_ratios

    def low(problem, profile, d):
        return {k: 0.5 * v for k, v in honest(problem, profile, d).items()}

    monkeypatch.setattr(rb, "coarse_ratios", low)
    first = plan(PlanningProblem.create(PHX, E_BENCH), "quintic")
    pr = PlanningProblem.create(PHX, np.radians([-4.0, 3.0, 5.0]), start=first.state_at(0.2))
    res = plan(pr, "ruckig")
    check(res)
    redo = res.details["coarse_rounds"]
    assert max(redo["dense_check"].values()) > 1.0 and "dense_check" not in res.details


def test_a_table_that_underestimates_is_caught_by_the_dense_check(monkeypatch) -> None:
    """Should the table read the rates too low, the profile it picks breaks a limit in the
    dense check, and the rounds run again on the joint pass: the plan is still within every
    limit, and ``details`` says what happened."""
    from planners.backends.ruckig import backend as rb

    honest = rb.table_ratios

    def low(*args, **kw):
        return {k: 0.5 * v for k, v in honest(*args, **kw).items()}

    monkeypatch.setattr(rb, "table_ratios", low)
    res = plan(PlanningProblem.create(PHX, E_BENCH), "ruckig")
    check(res)
    redo = res.details["coarse_rounds"]
    assert max(redo["dense_check"].values()) > 1.0 and "dense_check" not in res.details
    assert max(max(r["ratios"].values()) for r in res.details["round_log"][-1:]) <= 1.0


def test_a_duration_below_the_minimum_is_checked_densely_before_it_is_squeezed() -> None:
    """The squeezed answer is not the profile the rounds chose, so the back-end checks that
    profile on the verifier's grid itself (its minimum T is what ``min_feasible_T`` says)."""
    import time

    from planners.planning import get_backend

    T = plan(PlanningProblem.create(PHX, E_BENCH), "ruckig").duration
    pr = PlanningProblem.create(PHX, E_BENCH, duration=0.8 * T)
    out = get_backend("ruckig").solve(pr, time.perf_counter() + 10)
    assert out.status == Status.INFEASIBLE and out.refine is None
    assert out.details["min_feasible_T"] == pytest.approx(T, rel=1e-9)
    assert max(out.details["dense_check"].values()) <= 1.0


def test_a_round_sees_every_phase_of_the_profile_at_both_of_its_ends() -> None:
    """The rounds' coarse grid: increasing, from 0 to T, with every phase boundary and the
    instant just before it, where the jerk is the ending phase's (the profile's own states)."""
    import time

    from planners.backends.ruckig.table import BEFORE, N_ROUND, round_grid
    from planners.planning import get_backend

    out = get_backend("ruckig").solve(
        PlanningProblem.create(PHX, E_BENCH), time.perf_counter() + 10
    )
    profile = out.motion.profile
    t = round_grid(profile)
    T = profile.duration
    assert t[0] == 0.0 and t[-1] == T and np.all(np.diff(t) > 0) and len(t) > N_ROUND + 1
    inner = profile.t0[0][(profile.t0[0] > 0) & (profile.t0[0] < T)]
    assert len(inner) >= 3 and np.isin(inner, t).all() and np.isin(inner * (1 - BEFORE), t).all()
    jerk_at = profile.states(inner)[3][:, 0]
    jerk_before = profile.states(inner * (1 - BEFORE))[3][:, 0]
    phases = profile.j[0][np.searchsorted(profile.t0[0], inner, side="right") - 1]
    np.testing.assert_array_equal(jerk_at, phases)  # the phase that starts there
    assert np.any(jerk_before != jerk_at)  # the one that ends there


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("phantomx", {}),
        ("pxmark4", {}),
        ("phantomx", {"jerk": np.array([40.0, 50.0, 60.0]), "omega_no_load": np.full(3, np.inf)}),
        ("phantomx", {"torque": np.array([0.3, 0.05, 0.4])}),  # no room at rest for some
    ],
)
def test_the_compiled_table_round_gives_the_numpy_shares(name, overrides) -> None:
    """A round's shares off the table: the compiled pass and the numpy arrays agree (to 1e-12)
    for the chosen profile and time-scaled ones (faster: over the limits; slower: within), with
    or without a jerk limit and a torque-speed line, and with joints whose torque at rest
    leaves no room (inf); a NaN in the table (a foot out of reach) gives None from both."""
    import time
    from dataclasses import replace

    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.shares import table_ratios
    from planners.backends.ruckig.table import PathTable
    from planners.limits import Limits
    from planners.planning import get_backend

    robot = get_preset(name)
    lim = Limits.from_robot(robot, **overrides)
    pr = PlanningProblem.create(robot, np.radians([9.0, -5.0, 6.0]), limits=lim)
    free = PlanningProblem.create(robot, np.radians([9.0, -5.0, 6.0]))
    out = get_backend("ruckig").solve(free, time.perf_counter() + 10)
    ends = PostureEnds.of(pr)
    table = PathTable.of(pr, ends)
    assert table is not None
    profile = out.motion.profile
    seen_inf = False
    for k in (0.5, 0.9, 1.0, 1.7):
        prof = profile.lasting(profile.duration * k)
        a = table_ratios(table, pr, prof, ends.d)
        b = table_ratios(table, pr, prof, ends.d, engine="numpy")
        assert a is not None and b is not None and a.keys() == b.keys()
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-300), key
        seen_inf |= max(a.values()) >= 1e9
    assert seen_inf == ("torque" in overrides)
    # a profile off the straight line (one coordinate shifted by 1e-6 of the move): both forms
    # map it exactly, as dense_ratios does
    from planners.backends.ruckig.profile import Profile
    from planners.backends.ruckig.shares import dense_ratios

    shift = np.zeros_like(profile.p)
    shift[1] = 1e-6 * np.abs(ends.x1 - ends.x0).max()
    off = Profile(profile.t0, profile.j, profile.p + shift, profile.v, profile.a, profile.duration)
    exact = dense_ratios(pr, off, ends.d)
    assert table_ratios(table, pr, off, ends.d) == exact
    assert table_ratios(table, pr, off, ends.d, engine="numpy") == exact
    rows = table.rows.copy()
    rows[20, 0, 1, 2] = np.nan
    broken = replace(table, rows=rows)
    assert table_ratios(broken, pr, profile, ends.d) is None
    assert table_ratios(broken, pr, profile, ends.d, engine="numpy") is None


def test_a_profile_without_a_brake_reads_alike_as_arrays_and_phase_by_phase() -> None:
    """From rest no coordinate brakes: the array reading of the seven phases gives exactly the
    phase-by-phase one's times, jerks and states (the moving start's path, which may brake)."""
    import ruckig

    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.backend import _input
    from planners.backends.ruckig.limits import posture_limits
    from planners.backends.ruckig.profile import Profile
    from planners.backends.ruckig.shares import jerk_limit

    pr = PlanningProblem.create(PHX, E_BENCH)
    ends = PostureEnds.of(pr)
    base = posture_limits(pr, ends.x0, ends.v0, ends.x1, ends.d, jerk_limit(pr.limits))
    otg, inp, traj = ruckig.Ruckig(ends.d), _input(ruckig, pr, ends), ruckig.Trajectory(ends.d)
    inp.max_velocity = base["velocity"].tolist()
    inp.max_acceleration = base["acceleration"].tolist()
    inp.max_jerk = base["jerk"].tolist()
    otg.calculate(inp, traj)
    profiles = traj.profiles[-1]
    assert not any(t > 0 for p in profiles for t in p.brake.t)
    a = Profile.of(traj, ends.d)
    b = Profile.braking(profiles, ends.d, float(traj.duration))
    for name in ("t0", "j", "p", "v", "a"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.duration == b.duration


@settings(max_examples=12, deadline=None)
@given(
    st.tuples(*(st.floats(-12.0, 12.0) for _ in range(3))),
    st.tuples(*(st.floats(-0.01, 0.01) for _ in range(3))),
)
def test_the_coarse_rounds_land_where_the_dense_ones_do(E_deg, dp) -> None:
    """Over random goals from rest: the rounds on the coarse grid (the table) end as the rounds
    on the verifier's grid do — the same number of rounds' worth of T, within 1 % — and their
    plan is within every limit by the verifier's report (a broken limit there would have sent
    them to the dense rounds, which then decide)."""
    import time

    from planners.backends.kit import MIN_T, is_null_move
    from planners.backends.ruckig import backend as rb
    from planners.backends.ruckig.shares import dense_ratios
    from planners.planning import get_backend

    pr = PlanningProblem.create(
        PHX, np.radians(E_deg), goal_position=PHX.default_body_position + np.array(dp)
    )
    res = plan(pr, "ruckig")
    if res.status != Status.OK:  # a goal outside the workspace: said, with the leg
        assert res.status == Status.INFEASIBLE and res.message
        return
    check(res)
    if is_null_move(pr):  # held, no rounds
        return
    coarse_T = res.details["T"]
    honest = rb.table_ratios
    try:
        rb.table_ratios = lambda table, problem, profile, d: dense_ratios(problem, profile, d)
        dense = get_backend("ruckig").solve(pr, time.perf_counter() + 10)
    finally:
        rb.table_ratios = honest
    assert dense.status == Status.OK
    assert abs(coarse_T - dense.details["T"]) <= 1e-2 * dense.details["T"]
    used = max(res.details["dense_check"].values())
    floor = max(pr.options.min_duration, MIN_T)  # a tiny move takes the shortest T planned
    assert used <= 1.0 and (used >= 0.97 or coarse_T <= floor * (1 + 1e-9))


@pytest.mark.parametrize(
    "overrides",
    [{}, {"torque": np.array([0.3, 0.05, 0.4])}, {"jerk": np.array([400.0, 500.0, 600.0])}],
)
def test_a_moving_starts_compiled_round_gives_the_numpy_shares(overrides) -> None:
    """A moving start's round on the coarse grid: the compiled pass over the sampled rates and
    torques and the numpy arrays agree (to 1e-12) on several starts, with and without a jerk
    limit, and with joints whose torque at rest leaves no room (inf)."""
    import time

    from planners.backends.kit import PostureEnds
    from planners.backends.ruckig.shares import coarse_ratios
    from planners.planning import get_backend

    lim = Limits.from_robot(PHX, **overrides)
    seen, seen_inf = 0, False
    for start in seeded_moving_starts(4):
        free = PlanningProblem.create(PHX, np.radians([4.0, -3.0, 5.0]), start=start)
        out = get_backend("ruckig").solve(free, time.perf_counter() + 10)
        if out.motion is None:
            continue
        pr = PlanningProblem.create(PHX, np.radians([4.0, -3.0, 5.0]), start=start, limits=lim)
        d = PostureEnds.of(pr).d
        a = coarse_ratios(pr, out.motion.profile, d)
        b = coarse_ratios(pr, out.motion.profile, d, engine="numpy")
        assert (a is None) == (b is None)
        if a is None or b is None:
            continue
        seen += 1
        assert a.keys() == b.keys()
        for key in a:
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=1e-300), key
        seen_inf |= max(a.values()) >= 1e9
    assert seen >= 2 and seen_inf == ("torque" in overrides)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    d=st.integers(1, 6),
    k=st.integers(1, 9),
    T=st.floats(0.01, 20.0),
)
def test_the_compiled_round_grid_is_the_numpy_one(seed: int, d: int, k: int, T: float) -> None:
    """The kernel's round grid (an insertion into the uniform one) holds exactly the times of
    table.round_grid: phase starts inside (0, T) and just before them, duplicates once, the
    starts at 0, at T and past it left out."""
    from planners.backends.ruckig.kernel import round_times
    from planners.backends.ruckig.profile import Profile
    from planners.backends.ruckig.table import BEFORE, N_ROUND, round_grid

    rng = np.random.default_rng(seed)
    t0 = np.sort(rng.uniform(-0.1 * T, 1.1 * T, (d, k)), axis=1)
    t0[:, 0] = 0.0
    if k > 2:
        t0[0, 1] = t0[0, 2]  # a zero-length phase: a boundary twice
        t0[-1, -1] = T  # a boundary at the end
        t0[0, -1] = T / N_ROUND * 3  # on a uniform time
    zeros = np.zeros_like(t0)
    want = round_grid(Profile(t0, zeros, zeros, zeros, zeros, T))
    got = round_times(t0, T, N_ROUND, BEFORE)
    np.testing.assert_array_equal(got, want)
