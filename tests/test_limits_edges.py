"""Every check's rule at its limit: a value exactly at the limit passes, just past it fails
(|value| ≤ limit, q_min ≤ q ≤ q_max, value ≥ floor), also for floors at or below zero."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from helpers import quintic_trajectory

from planners import Stance, get_preset
from planners.kinematics import normalised_manipulability
from planners.limits import Limits
from planners.metrics import trajectory_torques
from planners.verify import verify

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)
TRAJ = quintic_trajectory(PHX, STANCE, np.radians([5.0, 6.0, -8.0]), T=1.0, dt=0.002)
LIM = Limits.from_robot(PHX)
UP = 1.0 + 1e-12


def peak(a: np.ndarray) -> np.ndarray:
    """Per joint type (3,), the largest |value| over samples and legs."""
    return np.abs(a).reshape(-1, 3).max(axis=0)


@pytest.mark.parametrize(
    ("check", "field", "values"),
    [
        ("joint_velocity", "velocity", lambda: peak(TRAJ.qd)),
        ("joint_acceleration", "acceleration", lambda: peak(TRAJ.qdd)),
        ("joint_torque", "torque", lambda: peak(trajectory_torques(PHX, STANCE, TRAJ))),
    ],
)
def test_rate_and_torque_checks_at_and_past_the_limit(check, field, values) -> None:
    at = values()
    base = replace(LIM, omega_no_load=np.full(3, np.inf))  # the torque-speed line off
    rep = verify(PHX, STANCE, TRAJ, replace(base, **{field: at}))
    assert rep[check].status == "passed" and rep[check].worst.ratio == pytest.approx(1.0)
    assert rep[check].worst.margin == pytest.approx(0.0, abs=1e-12)
    past = at.copy()
    j = int(np.argmax(at))
    past[j] = at[j] / UP**4  # the binding joint's limit a hair below its peak
    rep = verify(PHX, STANCE, TRAJ, replace(base, **{field: past}))
    assert rep[check].status == "failed" and rep[check].n_failed >= 1
    assert rep[check].worst.margin < 0 and rep[check].worst.ratio > 1.0
    assert not rep.feasible and rep.summary().startswith("infeasible: ") and check in rep.summary()


def test_jerk_check_at_and_past_the_limit() -> None:
    jerk = np.gradient(TRAJ.qdd, TRAJ.t, axis=0, edge_order=2)
    at = peak(jerk)
    assert verify(PHX, STANCE, TRAJ, replace(LIM, jerk=at))["joint_jerk"].status == "passed"
    rep = verify(PHX, STANCE, TRAJ, replace(LIM, jerk=at / UP**4))
    assert rep["joint_jerk"].status == "failed"


def test_position_limits_at_and_past() -> None:
    hi = np.nanmax(TRAJ.q, axis=0)  # (6, 3) per leg and joint
    q_max = PHX.q_max.copy()
    q_max[1, 1] = hi[1, 1]  # RM.femur exactly at its highest value
    rep = verify(PHX, STANCE, TRAJ, replace(LIM, q_max=q_max))
    assert rep["joint_position"].status == "passed"
    q_max[1, 1] = np.nextafter(hi[1, 1], -np.inf)
    rep = verify(PHX, STANCE, TRAJ, replace(LIM, q_max=q_max))
    c = rep["joint_position"]
    assert c.status == "failed" and c.worst.joint == "RM.femur" and c.n_failed == 1
    q_min = PHX.q_min.copy()
    lo = np.nanmin(TRAJ.q, axis=0)
    q_min[4, 2] = lo[4, 2]
    assert verify(PHX, STANCE, TRAJ, replace(LIM, q_min=q_min))["joint_position"].passed
    q_min[4, 2] = np.nextafter(lo[4, 2], np.inf)
    c = verify(PHX, STANCE, TRAJ, replace(LIM, q_min=q_min))["joint_position"]
    assert c.status == "failed" and c.worst.joint == "LM.tibia"


def test_floors_at_and_past_including_zero_and_negative() -> None:
    w = normalised_manipulability(TRAJ.q, PHX.link_lengths).min()
    assert verify(PHX, STANCE, TRAJ, replace(LIM, manipulability_floor=float(w)))[
        "singularity"
    ].passed
    c = verify(PHX, STANCE, TRAJ, replace(LIM, manipulability_floor=float(w) * UP**4))[
        "singularity"
    ]
    assert c.status == "failed" and c.worst.margin < 0
    margin = float(STANCE.stability_margin(TRAJ.position).min())
    assert verify(PHX, STANCE, TRAJ, replace(LIM, min_stability_margin=margin))["stability"].passed
    c = verify(PHX, STANCE, TRAJ, replace(LIM, min_stability_margin=margin * UP**4))["stability"]
    assert c.status == "failed"
    # floors at and below zero keep the rule "value ≥ floor"
    for floor in (0.0, -0.01):
        assert verify(PHX, STANCE, TRAJ, replace(LIM, min_stability_margin=floor))[
            "stability"
        ].passed
    off = replace(TRAJ, position=TRAJ.position + [0.5, 0.0, 0.0])  # CoM 0.28 m outside
    for floor in (0.0, -0.01, -0.2):
        c = verify(PHX, STANCE, off, replace(LIM, min_stability_margin=floor))["stability"]
        assert c.status == "failed" and c.worst.value < floor
    assert verify(PHX, STANCE, off, replace(LIM, min_stability_margin=-0.5))["stability"].passed


def test_torque_speed_line_at_and_past() -> None:
    tau = np.abs(trajectory_torques(PHX, STANCE, TRAJ))
    qd = np.abs(TRAJ.qd)
    w0 = LIM.omega_no_load
    # the stall torque that puts the worst sample exactly on the line |τ| = τs (1 − |q̇|/ω0)
    need = (tau / (1.0 - qd / w0)).reshape(-1, 3).max(axis=0)
    lim = replace(LIM, tau_stall=need, torque=np.minimum(LIM.torque, need))
    c = verify(PHX, STANCE, TRAJ, lim)["torque_speed"]
    assert c.status == "passed" and c.worst.ratio == pytest.approx(1.0)
    c = verify(PHX, STANCE, TRAJ, replace(lim, tau_stall=need / UP**4))["torque_speed"]
    assert c.status == "failed"


def test_foot_drift_at_and_past_its_tolerance() -> None:
    q = TRAJ.q.copy()
    q[100:, 0, 0] += 1e-7
    moved = replace(TRAJ, q=q)
    d = verify(PHX, STANCE, moved)["foot_drift"].worst.value
    assert verify(PHX, STANCE, moved, replace(LIM, foot_drift_tol=d))["foot_drift"].passed
    c = verify(PHX, STANCE, moved, replace(LIM, foot_drift_tol=d / UP**4))["foot_drift"]
    assert c.status == "failed" and c.worst.leg == "RF"


def test_summary_names_what_fails_and_feasible_only_when_all_pass() -> None:
    rep = verify(PHX, STANCE, TRAJ)
    assert rep.feasible and rep.summary() == "feasible"
    bad = verify(PHX, STANCE, TRAJ, replace(LIM, velocity=np.full(3, 0.01)))
    s = bad.summary()
    assert not bad.feasible and s.startswith("infeasible") and "joint_velocity" in s and " at " in s
    assert bad.first_failure.name == "joint_velocity"
