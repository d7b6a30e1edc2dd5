"""The ``optimal`` NLP's constraint rows, evaluated by CasADi at a trajectory, against the
verifier's own numbers for that trajectory at the node times: every joint's position, velocity,
acceleration, torque and torque-speed row, reach and the stability margin (so a wrong row cannot
hide behind the tightening rounds, which only see the verifier)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from planners import get_preset
from planners.backends import optimal as ob
from planners.limits import Limits
from planners.metrics import trajectory_torques
from planners.planning import BodyState, PlanningProblem
from planners.stance import Stance

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
N = 6


OFFSET = np.array([0.3, -0.2, 0.05])  # world: a stance away from the origin


@pytest.fixture(scope="module")
def rows():
    lim = Limits.from_robot(PHX, min_stability_margin=0.01)
    # five legs, away from the world origin: the centroid of the feet is neither the origin
    # nor under the body, so the wrench's moment arm (CoM − centroid) matters
    support = ("RF", "RM", "RR", "LR", "LF")
    base = Stance.default(PHX, support)
    stance = Stance(support, base.feet_world + OFFSET)
    p0 = PHX.default_body_position + OFFSET
    pr = PlanningProblem.create(
        PHX,
        G,
        objective="min_jerk",
        nodes=N,
        limits=lim,
        stance=stance,
        start=BodyState(position=p0, euler=np.zeros(3)),
        goal_position=p0,
    )
    d = 3
    x0, x1 = np.zeros(3), G
    B = np.eye(d)
    T = 0.5
    nlp = ob.nlp_for(pr, d, d, pr.options.of(ob.OptimalOptions))[0]
    y_start = np.zeros(3 * d)
    y_goal = x1 - x0
    w = ob.warm_start(nlp, y_start, y_goal, T)
    scale = dict.fromkeys(ob.SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    p = ob.params(pr, nlp, x0, B, y_goal, T, scale, extra)
    g = np.asarray(nlp.solver.get_function("nlp_g")(w, p)).ravel()
    traj = ob.Motion(pr, nlp, w, x0, B, T)(np.linspace(0.0, T, N + 1))
    # the warm start is the quintic at the nodes, with jerks from differences: the motion is
    # exact at each interval's start, so nodes 0 … N − 1 are compared
    return pr, traj.take(slice(N)), list(zip(nlp.labels, g, strict=True))


def _node(by_label: list[tuple[str, float]], what: str) -> np.ndarray:
    """Rows named ``<what> at node k``, as an array over k < N."""
    out = np.full(N + 1, np.nan)
    for label, v in by_label:
        m = re.fullmatch(re.escape(what) + r" at node (\d+)", label)
        if m:
            out[int(m.group(1))] = v
    assert np.isfinite(out).all(), what
    return out[:N]


def test_joint_rows_are_the_verifiers_values(rows) -> None:
    pr, traj, by_label = rows
    lim = pr.limits
    tau = trajectory_torques(PHX, pr.stance, traj)
    idx = pr.stance.leg_index
    for li, leg in enumerate(pr.stance.support):
        for j, joint in enumerate(("coxa", "femur", "tibia")):
            name = f"{leg}.{joint}"
            lo, hi = lim.q_min[idx[li], j], lim.q_max[idx[li], j]
            want = (traj.q[:, li, j] - (lo + hi) / 2) / ((hi - lo) / 2)
            np.testing.assert_allclose(_node(by_label, f"{name} position limit"), want, atol=1e-9)
            np.testing.assert_allclose(
                _node(by_label, f"{name} velocity limit"),
                traj.qd[:, li, j] / lim.velocity[j],
                atol=1e-9,
            )
            a = traj.qdd[:, li, j] / lim.acceleration[j]
            np.testing.assert_allclose(_node(by_label, f"{name} acceleration limit"), a, atol=1e-7)
            np.testing.assert_allclose(
                _node(by_label, f"{name} torque limit"), tau[:, li, j] / lim.torque[j], atol=1e-7
            )


def test_torque_speed_reach_and_stability_rows(rows) -> None:
    pr, traj, by_label = rows
    lim = pr.limits
    tau = trajectory_torques(PHX, pr.stance, traj)
    _, l2, l3 = PHX.link_lengths
    # the two torque-speed rows of RM.femur: (τ ± τs q̇ / ω0) / τs
    li, j = pr.stance.support.index("RM"), 1
    both = [v for k, v in by_label if k == "RM.femur torque-speed line at node 3"]
    ts = lim.tau_stall[j]
    want = sorted(
        (tau[3, li, j] + s * ts * traj.qd[3, li, j] / lim.omega_no_load[j]) / ts for s in (1, -1)
    )
    np.testing.assert_allclose(sorted(both), want, atol=1e-7)
    # reach: D² of each leg's foot from its femur joint, from the joint angles
    c2, c23 = np.cos(traj.q[..., 1]), np.cos(traj.q[..., 1] + traj.q[..., 2])
    s2, s23 = np.sin(traj.q[..., 1]), np.sin(traj.q[..., 1] + traj.q[..., 2])
    D2 = (l2 * c2 + l3 * c23) ** 2 + (l2 * s2 + l3 * s23) ** 2
    for li, leg in enumerate(pr.stance.support):
        np.testing.assert_allclose(_node(by_label, f"{leg} reach"), D2[:, li], rtol=1e-9)
    # stability: the tightest edge row is the CoM margin minus the minimum
    stab = np.full(N + 1, np.inf)
    for label, v in by_label:
        m = re.fullmatch(r"static stability margin at node (\d+)", label)
        if m:
            stab[int(m.group(1))] = min(stab[int(m.group(1))], v)
    com = traj.position + traj.R @ PHX.com
    margin = pr.stance.stability_margin(com)
    np.testing.assert_allclose(stab[:N], margin - lim.min_stability_margin, atol=1e-9)


def test_singularity_rows_are_the_manipulability_floor(rows) -> None:
    """r² (1 − A²) − (floor Σl)² = (Σl)² (w² − floor²), w the verifier's normalised
    manipulability."""
    from planners.kinematics import normalised_manipulability

    pr, traj, by_label = rows
    L = PHX.link_lengths
    w = normalised_manipulability(traj.q, L)
    floor = pr.limits.manipulability_floor
    assert floor > 0
    for li, leg in enumerate(pr.stance.support):
        want = L.sum() ** 2 * (w[:, li] ** 2 - floor**2)
        np.testing.assert_allclose(_node(by_label, f"{leg} singularity floor"), want, atol=1e-12)


def _worst(ratio: float, margin: float):
    from types import SimpleNamespace

    return SimpleNamespace(ratio=ratio, margin=margin)


def test_tightening_rules() -> None:
    """Each failed check tightens its own limit by its overshoot plus TIGHTEN_MARGIN."""
    from types import SimpleNamespace

    k = 1.0 + ob.TIGHTEN_MARGIN
    failed = [
        SimpleNamespace(name="joint_velocity", worst=_worst(1.2, -0.3)),
        SimpleNamespace(name="joint_torque", worst=_worst(1.1, -0.01)),
        SimpleNamespace(name="joint_position", worst=_worst(1.01, -0.002)),
        SimpleNamespace(name="stability", worst=_worst(1.5, -0.004)),
        SimpleNamespace(name="singularity", worst=_worst(1.3, -0.01)),
        SimpleNamespace(name="friction_cone", worst=_worst(1.25, -0.5)),
        SimpleNamespace(name="clearance", worst=_worst(1.4, -0.01)),  # not in the NLP: left
        SimpleNamespace(name="joint_acceleration", worst=None),  # nothing measured: left
    ]
    scale = dict.fromkeys(ob.SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    over = ob.tighten(SimpleNamespace(failed=failed), scale, extra)
    assert over == {
        "joint_velocity": 1.2,
        "joint_torque": 1.1,
        "joint_position": 1.01,
        "stability": 1.5,
        "singularity": 1.3,
        "friction_cone": 1.25,
    }
    want = {
        "velocity": 1 / (1.2 * k),
        "acceleration": 1.0,
        "jerk": 1.0,
        "torque": 1 / (1.1 * k),
        "torque_speed": 1.0,
    }
    assert scale == pytest.approx(want, rel=1e-15)
    assert extra["q_margin"] == pytest.approx(0.002 * k + 1e-6, rel=1e-15)
    assert extra["stability"] == pytest.approx(0.004 * k + 1e-6, rel=1e-15)
    assert extra["floor"] == pytest.approx(1.3 * k, rel=1e-15)
    assert extra["friction"] == pytest.approx(1 / (1.25 * k), rel=1e-15)
    # a singularity far below its floor raises the floor at most twofold per round; an
    # infinite friction ratio (zero normal force) is not a friction limit to tighten
    failed = [
        SimpleNamespace(name="singularity", worst=_worst(5.0, -0.1)),
        SimpleNamespace(name="friction_cone", worst=_worst(np.inf, -1.0)),
    ]
    over = ob.tighten(SimpleNamespace(failed=failed), scale, extra)
    assert over == {"singularity": 5.0}
    assert extra["floor"] == pytest.approx(1.3 * k * 2.0 * k, rel=1e-15)
    assert extra["friction"] == pytest.approx(1 / (1.25 * k), rel=1e-15)


def test_reach_rows_are_strictly_inside_the_annulus() -> None:
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", nodes=N)
    nlp = ob.nlp_for(pr, 3, 3, pr.options.of(ob.OptimalOptions))[0]
    _, l2, l3 = PHX.link_lengths
    k = [i for i, lab in enumerate(nlp.labels) if lab.endswith("reach at node 2")]
    assert len(k) == 6
    np.testing.assert_allclose(nlp.lbg[k], (l2 - l3) ** 2 * (1 + 1e-6), rtol=1e-15)
    np.testing.assert_allclose(nlp.ubg[k], (l2 + l3) ** 2 * (1 - 1e-6), rtol=1e-15)


def test_the_acceleration_warm_start_is_the_quintic_with_mean_accelerations() -> None:
    from planners.backends.quintic import general_quintic

    pr = PlanningProblem.create(PHX, G, objective="min_time", follow_path=True, nodes=N)
    nlp = ob.nlp_for(pr, 3, 1, pr.options.of(ob.OptimalOptions))[0]
    assert nlp.order == 2 and nlp.free_time
    T = 0.5
    w = ob.warm_start(nlp, np.zeros(3), np.ones(1), T)
    t = np.linspace(0.0, T, N + 1)
    y, yd, _ = general_quintic(np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1), T, t)
    Y = w[: 2 * (N + 1)].reshape(N + 1, 2)
    np.testing.assert_allclose(Y, np.hstack([y, yd]), atol=1e-15)
    U = w[2 * (N + 1) : 2 * (N + 1) + N]
    np.testing.assert_allclose(U, np.diff(yd[:, 0]) / (T / N), rtol=1e-12)
    assert w[2 * (N + 1) + N] == T and len(w) == 2 * (N + 1) + N + 1


def test_jerk_weights_of_translation_are_one_over_the_feet_radius() -> None:
    """Translation's jerk is weighted by 1/ℓ, ℓ the feet's mean distance from their centroid
    (independent of where the stance is); J_ref is the quintic's weighted jerk cost."""
    support = ("RF", "RM", "RR", "LR", "LF")
    feet = Stance.default(PHX, support).feet_world + OFFSET
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", nodes=N, stance=Stance(support, feet))
    nlp = ob.nlp_for(pr, 6, 6, pr.options.of(ob.OptimalOptions))[0]
    ell = np.mean([np.linalg.norm(f - feet.mean(axis=0)) for f in feet])
    dx = np.array([0.05, -0.02, 0.1, 0.01, 0.02, -0.005])
    scale = dict.fromkeys(ob.SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    T = 0.7
    p = ob.params(pr, nlp, np.zeros(6), np.eye(6), dx, T, scale, extra)
    wts = p[nlp.layout.slices["weights"]]
    np.testing.assert_allclose(wts, [1, 1, 1, 1 / ell, 1 / ell, 1 / ell], rtol=1e-12)
    J_ref = p[nlp.layout.slices["J_ref"]][0]
    assert J_ref == pytest.approx(720.0 * np.sum((wts * dx) ** 2) / T**5, rel=1e-12)
