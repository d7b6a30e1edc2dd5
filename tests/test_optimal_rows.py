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
from planners.planning import PlanningProblem

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
N = 6


@pytest.fixture(scope="module")
def rows():
    lim = Limits.from_robot(PHX, min_stability_margin=0.01)
    pr = PlanningProblem.create(PHX, G, objective="min_jerk", nodes=N, limits=lim)
    d = 3
    x0, x1 = np.zeros(3), G
    B = np.eye(d)
    T = 0.5
    nlp = ob._get_nlp(pr, d, d, "min_jerk")
    y_start = np.zeros(3 * d)
    y_goal = x1 - x0
    w = ob._warm_start(nlp, y_start, y_goal, T)
    scale = dict.fromkeys(ob.SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    p = ob._params(pr, nlp, x0, B, y_start, y_goal, T, scale, extra)
    g = np.asarray(nlp.solver.get_function("nlp_g")(w, p)).ravel()
    traj = ob._Motion(pr, nlp, w, x0, B, d, T)(np.linspace(0.0, T, N + 1))
    # the warm start is the quintic at the nodes, with jerks from differences: the motion is
    # exact at each interval's start, so nodes 0 … N − 1 are compared
    return pr, _first(traj), list(zip(nlp.labels, g, strict=True))


def _first(traj):
    from dataclasses import replace

    names = ("t", "position", "velocity", "acceleration", "euler", "omega", "omega_dot", "q",
             "qd", "qdd")  # fmt: skip
    return replace(traj, **{k: getattr(traj, k)[:N] for k in names})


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
            np.testing.assert_allclose(_node(by_label, f"{name} position limit"), want,
                                       atol=1e-9)  # fmt: skip
            np.testing.assert_allclose(_node(by_label, f"{name} velocity limit"),
                                       traj.qd[:, li, j] / lim.velocity[j], atol=1e-9)  # fmt: skip
            a = traj.qdd[:, li, j] / lim.acceleration[j]
            np.testing.assert_allclose(_node(by_label, f"{name} acceleration limit"), a, atol=1e-7)
            np.testing.assert_allclose(_node(by_label, f"{name} torque limit"),
                                       tau[:, li, j] / lim.torque[j], atol=1e-7)  # fmt: skip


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
