"""The symbolic model of the ``optimal`` back-end: the core's kinematics and statics in CasADi.

Each function mirrors one numeric definition of the core, term for term, so the NLP's rows are
the verifier's numbers at the nodes (tests/test_optimal_rows.py evaluates both on the same
inputs): :func:`rotation` is :func:`planners.rotations.euler_to_matrix`, :func:`leg_ik` the
corrected IK of :mod:`planners.kinematics` (knee-down branch), :func:`body_rates` the body's ω
and ω̇ from Ṙ Rᵀ, :func:`support_wrench` the Newton–Euler wrench of :mod:`planners.statics`
about the feet's centroid and :func:`joint_torques` τ = −Jᵀ Rᵀ f.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...robot import GRAVITY, Robot


def rotation(ca: Any, E: Any) -> Any:
    """O_R_C of Euler (ψ, θ, φ), Z-Y-X, as planners.rotations."""
    cps, sps = ca.cos(E[0]), ca.sin(E[0])
    cth, sth = ca.cos(E[1]), ca.sin(E[1])
    cph, sph = ca.cos(E[2]), ca.sin(E[2])
    return ca.vertcat(
        ca.horzcat(cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * sth * cph),
        ca.horzcat(sps * cth, cps * cph + sps * sth * sph, -cps * sph + sps * sth * cph),
        ca.horzcat(-sth, cth * sph, cth * cph),
    )


def leg_ik(
    ca: Any, R: Any, pos: Any, foot_world: Any, hip: np.ndarray, eta: float, L: np.ndarray
) -> tuple[Any, Any, Any, Any]:
    """One support leg: joint angles ``q (3,)`` of its foot (world) at body pose (pos, R), with
    the squared hip–ankle distance D², the foot's distance r from the coxa axis and the cosine
    of the knee's interior angle (for the reach and singularity rows)."""
    l1, l2, l3 = (float(v) for v in L)
    foot = R.T @ (foot_world - pos) - ca.DM(hip)
    fx, fy, fz = foot[0], foot[1], foot[2]
    r = ca.sqrt(fx * fx + fy * fy)
    xp = r - l1
    D2 = xp * xp + fz * fz
    cos_knee = (l2 * l2 + l3 * l3 - D2) / (2 * l2 * l3)
    cos_hip = (l2 * l2 - l3 * l3 + D2) / (2 * l2 * ca.sqrt(D2))
    q = ca.vertcat(
        ca.atan2(fy, eta * fx), ca.atan2(fz, xp) + ca.acos(cos_hip), ca.acos(cos_knee) - math.pi
    )
    return q, D2, r, cos_knee


def body_rates(ca: Any, R: Any, ys: Any, yds: Any, ydds: Any) -> tuple[Any, Any]:
    """World ω and ω̇ from R(y) by automatic differentiation along (y, ẏ, ÿ): [ω]× = Ṙ Rᵀ."""
    Rd = ca.reshape(ca.jtimes(ca.vec(R), ys, yds), 3, 3)
    W = Rd @ R.T
    om = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
    om_d = ca.jtimes(om, ys, yds) + ca.jtimes(om, yds, ydds)
    return om, om_d


def support_wrench(
    ca: Any, robot: Robot, R: Any, pos: Any, acc: Any, om: Any, om_d: Any, feet: Any, m: int
) -> tuple[Any, Any]:
    """The wrench ``(6,)`` the feet must supply — m (c̈ + g ẑ) and I ω̇ + ω × I ω — taken about
    the feet's centroid, and the CoM ``(3,)``; ``feet (3, m)`` world columns."""
    rc = R @ ca.DM(robot.com)
    c_dd = acc + ca.cross(om_d, rc) + ca.cross(om, ca.cross(om, rc))
    F = robot.mass * (c_dd + ca.DM([0.0, 0.0, GRAVITY]))
    I_w = R @ ca.DM(np.asarray(robot.inertia_body)) @ R.T
    M = I_w @ om_d + ca.cross(om, I_w @ om)
    com = pos + rc
    centroid = ca.sum2(feet) / m
    return ca.vertcat(F, M + ca.cross(com - centroid, F)), com


def joint_torques(ca: Any, q: Any, R: Any, f: Any, eta: np.ndarray, L: np.ndarray) -> Any:
    """τ ``(3m,)`` = −J(q_i)ᵀ Rᵀ f_i per leg, for world foot forces ``f (3m,)`` (the reaction
    on the foot, as planners.statics.joint_torques)."""
    l1, l2, l3 = (float(v) for v in L)
    qs = ca.SX.sym("qs", 3)
    tau = []
    for i in range(len(eta)):
        c1, s1 = ca.cos(qs[0]), ca.sin(qs[0])
        rr = l1 + l2 * ca.cos(qs[1]) + l3 * ca.cos(qs[1] + qs[2])
        fk = ca.vertcat(eta[i] * c1 * rr, s1 * rr, l2 * ca.sin(qs[1]) + l3 * ca.sin(qs[1] + qs[2]))
        J = ca.Function("J", [qs], [ca.jacobian(fk, qs)])(q[3 * i : 3 * i + 3])
        tau.append(-(J.T @ (R.T @ f[3 * i : 3 * i + 3])))
    return ca.vertcat(*tau)
