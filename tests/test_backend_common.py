"""The helpers every path back-end shares (planners/backends/kit.py): the messages that name
what fails with its numbers, the moving start along the path, the Euler rates of a start, and
the path derivatives against finite differences."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planners import get_preset
from planners.backends.kit import (
    TIGHTEN_MARGIN,
    check_straight_path,
    describe_failures,
    failure_values,
    path_derivatives,
    rescale,
    start_euler_rates,
    start_path_speed,
    straight_path,
    violation_message,
)
from planners.planning import BodyState, FieldError, PlanningProblem
from planners.robot import LEG_NAMES
from planners.rotations import euler_accels_to_omega_dot, euler_rates_to_omega
from planners.workspace import PathLimit, PoseFeasibility

PHX = get_preset("phantomx")
P0 = PHX.default_body_position
GOAL = np.radians([4.0, 5.0, -6.0])


@pytest.mark.parametrize(
    ("first", "want"),
    [
        ("stability", ("stability", None, None)),
        ("LF.reach", ("reachability", "LF", None)),
        ("RM.clearance", ("reachability", "RM", None)),
        ("LR.singularity", ("singularity", "LR", None)),
        ("RF.femur", ("joint_position", "RF", "RF.femur")),
        ("RR.tibia", ("joint_position", "RR", "RR.tibia")),
        ("something", ("unknown", None, None)),
    ],
)
def test_describe_failures_names_the_first_one(first, want) -> None:
    d = describe_failures(PathLimit(0.25, (first, "LM.coxa"), True))
    assert (d["constraint"], d["leg"], d["joint"]) == want
    assert d["fraction"] == 0.25 and d["failures"] == [first, "LM.coxa"]


def test_describe_failures_of_a_feasible_path() -> None:
    d = describe_failures(PathLimit(1.0, (), True))
    assert d["constraint"] == "unknown" and d["failures"] == []


def _problem(**kw) -> PlanningProblem:
    return PlanningProblem.create(PHX, GOAL, **kw)


def test_failure_values_give_the_numbers() -> None:
    pr = _problem()
    m = len(pr.stance.support)
    q = np.zeros((m, 3))
    lim = pr.limits
    k = pr.stance.support.index  # row in q
    i = LEG_NAMES.index  # row in the limits
    q[k("RM"), 1] = lim.q_max[i("RM"), 1] + 0.25  # RM.femur over its upper limit
    q[k("LF"), 2] = lim.q_min[i("LF"), 2] - 0.125  # LF.tibia under its lower limit
    q[k("LR"), 0] = lim.q_max[i("LR"), 0] + 1e-8  # LR.coxa on its limit (a bisected crossing)
    w = np.full(m, 0.5)
    w[k("RR")] = 0.0123
    pf = PoseFeasibility(
        False,
        (
            "stability",
            "RM.femur",
            "LF.tibia",
            "LR.coxa",
            "RF.reach",
            "LM.clearance",
            "RR.singularity",
        ),
        q,
        w,
        margin=-0.0042,
    )
    lines = failure_values(pr, pf)
    assert lines[0].startswith("static stability margin -4.2 mm is below the minimum ")
    assert f"{lim.min_stability_margin * 1e3:.1f} mm" in lines[0]
    hi = lim.q_max[i("RM"), 1]
    assert lines[1] == f"RM.femur = {hi + 0.25:.4f} rad, beyond its upper limit {hi:.4f} rad"
    lo = lim.q_min[i("LF"), 2]
    assert lines[2] == f"LF.tibia = {lo - 0.125:.4f} rad, beyond its lower limit {lo:.4f} rad"
    assert lines[3] == f"LR.coxa reaches its upper limit {lim.q_max[i('LR'), 0]:.4f} rad"
    assert lines[4] == "RF: foot out of reach of the leg"
    assert lines[5] == "LM: a link would hit the body outline"
    assert lines[6] == (
        f"RR: normalised manipulability 0.0123 is below the floor {lim.manipulability_floor:.4f}"
    )
    # just inside the 1e-6 band of "reaches" and just outside it
    q[k("LR"), 0] = lim.q_min[i("LR"), 0] - 2e-6
    pf = replace(pf, failures=("LR.coxa",), q=q)
    assert failure_values(pr, pf)[0].startswith("LR.coxa = ")
    assert "lower limit" in failure_values(pr, pf)[0]
    # far past a limit (at twice it) is "beyond", never "reaches"
    hi_rf = lim.q_max[i("RF"), 0]
    assert hi_rf > 0
    q[k("RF"), 0] = 2.0 * hi_rf
    pf = replace(pf, failures=("RF.coxa",), q=q)
    assert failure_values(pr, pf)[0] == (
        f"RF.coxa = {2 * hi_rf:.4f} rad, beyond its upper limit {hi_rf:.4f} rad"
    )


def test_a_straight_path_out_of_the_workspace_is_named_with_its_values() -> None:
    pr = _problem()
    assert check_straight_path(pr) is None
    far = PlanningProblem.create(PHX, np.radians([0.0, 0.0, 0.0]), goal_position=P0 + [0.2, 0, 0])
    v = check_straight_path(far)
    assert v is not None and 0.0 < v["fraction"] < 1.0 and v["values"]
    msg = violation_message(v)
    assert msg.startswith(f"the posture path leaves the workspace at σ = {v['fraction']:.4f}")
    assert "; ".join(v["values"]) in msg
    assert violation_message({**v, "fraction": 0.0}).startswith(
        "the posture path leaves the workspace at the start: "
    )
    assert violation_message({**v, "values": None}).endswith("; ".join(v["failures"]))


def _moving(problem: PlanningProblem, sd0: float, **extra) -> PlanningProblem:
    path = straight_path(problem)
    from planners.rotations import euler_rates_to_omega as w_of

    Ed = sd0 * (path.E1 - path.E0)
    st = BodyState(
        position=path.p0,
        euler=path.E0,
        velocity=sd0 * (path.p1 - path.p0),
        omega=w_of(path.E0, Ed),
        **extra,
    )
    return replace(problem, start=st)


@pytest.mark.parametrize("sd0", [0.0, 0.3, 2.5])
def test_start_path_speed_along_the_path(sd0: float) -> None:
    pr = _problem(goal_position=P0 + [0.01, -0.005, 0.004])
    mv = _moving(pr, sd0)
    assert start_path_speed(mv, straight_path(mv)) == pytest.approx(sd0, rel=1e-12, abs=1e-15)
    # from a tilted start the tangent is E1 − E0, not E1
    tilted = replace(pr, start=BodyState(position=P0, euler=np.radians([2.0, -3.0, 1.5])))
    mv = _moving(tilted, sd0)
    assert start_path_speed(mv, straight_path(mv)) == pytest.approx(sd0, rel=1e-12, abs=1e-15)


def test_start_path_speed_refuses_what_it_cannot_continue() -> None:
    pr = _problem(goal_position=P0 + [0.01, -0.005, 0.004])
    path = straight_path(pr)
    with pytest.raises(FieldError, match="not along the straight path") as e:
        start_path_speed(_moving(pr, -0.5), path)  # backwards
    assert e.value.loc == ("start",)
    off = replace(pr, start=replace(_moving(pr, 1.0).start, velocity=np.array([0.0, 0.0, 0.1])))
    with pytest.raises(FieldError, match="not along the straight path"):
        start_path_speed(off, path)
    acc = _moving(pr, 1.0, acceleration=np.array([0.0, 0.0, 0.1]))
    with pytest.raises(FieldError, match="zero path acceleration"):
        start_path_speed(acc, path)
    spin = _moving(pr, 1.0, omega_dot=np.array([0.0, 0.1, 0.0]))
    with pytest.raises(FieldError, match="zero path acceleration"):
        start_path_speed(spin, path)
    # a null path cannot be continued at any speed
    still = replace(pr, goal=pr.start)
    with pytest.raises(FieldError):
        start_path_speed(
            replace(still, start=replace(pr.start, velocity=np.ones(3) * 1e-3)),
            straight_path(still),
        )


def test_start_path_speed_on_a_geodesic_path() -> None:
    pr = _problem(path="geodesic")
    path = straight_path(pr)
    from scipy.spatial.transform import Rotation

    from planners.rotations import euler_to_matrix

    R0 = euler_to_matrix(path.E0)
    rho = Rotation.from_matrix(R0.T @ euler_to_matrix(path.E1)).as_rotvec()
    st = replace(pr.start, omega=0.7 * (R0 @ rho))
    assert start_path_speed(replace(pr, start=st), path) == pytest.approx(0.7, rel=1e-12)


def test_start_euler_rates_invert_the_rate_maps() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        E = rng.uniform(-0.6, 0.6, 3)
        Ed, Edd = rng.normal(size=3), rng.normal(size=3)
        omega = euler_rates_to_omega(E, Ed)
        omega_dot = euler_accels_to_omega_dot(E, Ed, Edd)
        st = BodyState(position=P0, euler=E, omega=omega, omega_dot=omega_dot)
        got_d, got_dd = start_euler_rates(replace(_problem(), start=st))
        np.testing.assert_allclose(got_d, Ed, atol=1e-12)
        np.testing.assert_allclose(got_dd, Edd, atol=1e-11)
    st = BodyState(position=P0, euler=np.array([0.0, np.pi / 2, 0.0]))
    with pytest.raises(FieldError, match="Euler singularity") as e:
        start_euler_rates(replace(_problem(), start=st))
    assert e.value.loc == ("start", "euler")
    near = BodyState(position=P0, euler=np.array([0.0, np.pi / 2 - 1e-3, 0.0]))
    start_euler_rates(replace(_problem(), start=near))  # close to, not at, the singularity


def test_path_derivatives_match_finite_differences() -> None:
    pr = _problem(goal_position=P0 + [0.01, 0.0, -0.005])
    path = straight_path(pr)
    s = np.linspace(0.05, 0.95, 7)
    d = path_derivatives(pr, path, s, third=True)
    h = 1e-5
    hi, lo = path_derivatives(pr, path, s + h), path_derivatives(pr, path, s - h)
    np.testing.assert_allclose(d.d1, (hi.q - lo.q) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(d.d2, (hi.d1 - lo.d1) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(d.d3, (hi.d2 - lo.d2) / (2 * h), atol=1e-4)
    assert path_derivatives(pr, path, s).d3 is None
    # torques: at rest the quasi-static part; moving, affine in (s̈, ṡ²)
    np.testing.assert_allclose(d.torques(np.zeros(7), np.zeros(7)), d.tau)
    sd, sdd = np.full(7, 2.0), np.full(7, -3.0)
    np.testing.assert_allclose(d.torques(sd, sdd), d.tau - 3.0 * d.tau_sdd + 4.0 * d.tau_sd2)


def test_path_derivative_torques_are_the_verifiers_at_any_path_rates() -> None:
    """τ = τ0 + τ_s̈ s̈ + τ_ṡ² ṡ² against the minimum-norm torques of the mapped motion itself
    (body wrench, distribution and Jᵀ computed afresh at each (ṡ, s̈)): a swapped or mis-signed
    term fails, since ṡ² and s̈ vary independently here."""
    from planners.backends.kit import map_path
    from planners.statics import joint_torques, support_forces

    pr = _problem(goal_position=P0 + [0.012, -0.008, 0.006])
    path = straight_path(pr)
    s = np.linspace(0.0, 1.0, 9)
    rng = np.random.default_rng(3)
    sd, sdd = rng.uniform(0.0, 4.0, 9), rng.uniform(-30.0, 30.0, 9)
    d = path_derivatives(pr, path, s)
    mm = map_path(pr, path, s, s, sd, sdd)
    tr = mm.trajectory
    forces = support_forces(
        PHX, pr.stance.feet_world, tr.position, tr.R, tr.acceleration, tr.omega, tr.omega_dot
    )
    want = joint_torques(mm.jacobian, tr.R, forces)
    np.testing.assert_allclose(d.torques(sd, sdd), want, rtol=1e-9, atol=1e-12)
    assert np.abs(d.tau_sdd).max() > 1e-4 and np.abs(d.tau_sd2).max() > 1e-6  # both matter


def test_path_derivatives_are_frozen() -> None:
    import dataclasses

    pr = _problem()
    d = path_derivatives(pr, straight_path(pr), np.linspace(0.0, 1.0, 3))
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.s = np.zeros(3)  # type: ignore[misc]


def test_rescale_tightens_what_is_over_and_relaxes_towards_its_aim() -> None:
    """Over a limit: scale ÷ r (1 + margin), the others untouched; with relax (all within):
    each scale × aim / r, by default the tightening's landing point 1 / (1 + margin)."""
    scale = {"velocity": 1.0, "acceleration": 2.0}
    assert rescale(scale, {"velocity": 1.5, "acceleration": 0.5}) == {"velocity": 1.5}
    assert scale == {
        "velocity": pytest.approx(1 / (1.5 * (1 + TIGHTEN_MARGIN))),
        "acceleration": 2.0,
    }
    aimed = {"velocity": 1.0, "acceleration": 1.0}
    assert rescale(aimed, {"velocity": 0.5, "acceleration": 0.8}, relax=True, aim=0.99) == {}
    assert aimed == {"velocity": pytest.approx(1.98), "acceleration": pytest.approx(0.99 / 0.8)}
    default = {"jerk": 1.0}
    rescale(default, {"jerk": 0.5}, relax=True)
    assert default["jerk"] == pytest.approx(1 / (0.5 * (1 + TIGHTEN_MARGIN)))
    floored = {"jerk": 1.0}
    rescale(floored, {"jerk": 0.0}, relax=True, aim=0.99)
    assert floored["jerk"] == pytest.approx(990.0)  # r floored at 1e-3
