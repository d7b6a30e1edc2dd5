"""Leg kinematics of the 3R hexapod leg (DESIGN.md §2), vectorised over any leading shape.

All functions take joint angles ``q`` shaped ``(..., 3)`` (θ1 coxa, θ2 femur, θ3 tibia, rad) and
foot points shaped ``(..., 3)`` in the hip frame Gi (m). ``eta`` broadcasts against the leading
shape: a scalar for one leg, or shape ``(6,)`` for arrays shaped ``(..., 6, 3)``.

Inverse kinematics uses the corrected θ2 of DESIGN.md §2 (the paper's sign mirrors z) and the
knee-down branch θ3 ∈ [−π, 0].
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

ArrayLike = np.ndarray | float


class IKReason(IntEnum):
    """Why inverse kinematics rejected a foot point (0 = reachable)."""

    OK = 0
    TOO_FAR = 1  # D > l2 + l3: the foot is beyond the stretched femur + tibia
    TOO_CLOSE = 2  # D < |l2 - l3|: the foot is inside the folded knee's reach
    BEHIND_HIP = 3  # η·x ≤ 0: the foot is on the body side of the hip (leg would pass under it)


IK_REASON_TEXT = {
    IKReason.OK: "reachable",
    IKReason.TOO_FAR: "too far: beyond the stretched leg",
    IKReason.TOO_CLOSE: "too close: inside the folded leg",
    IKReason.BEHIND_HIP: "foot behind the hip: on the body side of the coxa",
}


@dataclass(frozen=True)
class IKSolution:
    """Result of :func:`ik`.

    Attributes:
        q: ``(..., 3)`` joint angles, rad; NaN where ``reachable`` is False.
        reachable: ``(...)`` bool mask.
        reason: ``(...)`` int8 :class:`IKReason` codes.
        jacobian: ``(..., 3, 3)`` foot Jacobian ∂p/∂q in the hip frame, or None if not asked for;
            meaningless (and partly NaN) where ``reachable`` is False.
    """

    q: np.ndarray
    reachable: np.ndarray
    reason: np.ndarray
    jacobian: np.ndarray | None = None


def fk(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """Foot position in the hip frame. ``q (..., 3)`` → ``(..., 3)`` metres."""
    l1, l2, l3 = lengths
    t1, t2, t3 = q[..., 0], q[..., 1], q[..., 2]
    t23 = t2 + t3
    r = l1 + l2 * np.cos(t2) + l3 * np.cos(t23)
    out = np.empty(np.broadcast_shapes(q.shape, np.shape(eta) + (3,)))
    out[..., 0] = eta * np.cos(t1) * r
    out[..., 1] = np.sin(t1) * r
    out[..., 2] = l2 * np.sin(t2) + l3 * np.sin(t23)
    return out


def jacobian(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """Analytic foot Jacobian ∂(x, y, z)/∂(θ1, θ2, θ3). ``q (..., 3)`` → ``(..., 3, 3)``."""
    _, l2, l3 = lengths
    t1, t2, t3 = q[..., 0], q[..., 1], q[..., 2]
    t23 = t2 + t3
    c1, s1 = np.cos(t1), np.sin(t1)
    r = lengths[0] + l2 * np.cos(t2) + l3 * np.cos(t23)
    dr2 = -l2 * np.sin(t2) - l3 * np.sin(t23)
    dr3 = -l3 * np.sin(t23)
    J = np.zeros(np.broadcast_shapes(q.shape[:-1], np.shape(eta)) + (3, 3))
    J[..., 0, 0] = -eta * s1 * r
    J[..., 0, 1] = eta * c1 * dr2
    J[..., 0, 2] = eta * c1 * dr3
    J[..., 1, 0] = c1 * r
    J[..., 1, 1] = s1 * dr2
    J[..., 1, 2] = s1 * dr3
    J[..., 2, 1] = l2 * np.cos(t2) + l3 * np.cos(t23)
    J[..., 2, 2] = l3 * np.cos(t23)
    return J


def jacobian_det(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """det J = −η · r · l2 · l3 · sin θ3. ``q (..., 3)`` → ``(...)``."""
    l1, l2, l3 = lengths
    r = l1 + l2 * np.cos(q[..., 1]) + l3 * np.cos(q[..., 1] + q[..., 2])
    return -eta * r * l2 * l3 * np.sin(q[..., 2])


def fk_bias_acceleration(
    q: np.ndarray, qd: np.ndarray, lengths: np.ndarray, eta: ArrayLike
) -> np.ndarray:
    """The velocity-product term J̇ q̇ of the foot acceleration p̈ = J q̈ + J̇ q̇, hip frame.

    ``q, qd (..., 3)`` → ``(..., 3)`` m/s². Closed form from differentiating the FK twice.
    """
    l1, l2, l3 = lengths
    t1, t2, t3 = q[..., 0], q[..., 1], q[..., 2]
    w1, w2 = qd[..., 0], qd[..., 1]
    w23 = w2 + qd[..., 2]
    t23 = t2 + t3
    c1, s1 = np.cos(t1), np.sin(t1)
    c2, s2, c23, s23 = np.cos(t2), np.sin(t2), np.cos(t23), np.sin(t23)
    r = l1 + l2 * c2 + l3 * c23
    rd = -(l2 * s2 * w2 + l3 * s23 * w23)
    rdd = -(l2 * c2 * w2 * w2 + l3 * c23 * w23 * w23)
    out = np.empty(np.broadcast_shapes(q.shape, np.shape(eta) + (3,)))
    out[..., 0] = eta * (-c1 * w1 * w1 * r - 2.0 * s1 * w1 * rd + c1 * rdd)
    out[..., 1] = -s1 * w1 * w1 * r + 2.0 * c1 * w1 * rd + s1 * rdd
    out[..., 2] = -(l2 * s2 * w2 * w2 + l3 * s23 * w23 * w23)
    return out


_BLOCK = 2048  # rows per block: temporaries stay in cache (see bench/bench_kinematics.py)


def ik(
    p: np.ndarray, lengths: np.ndarray, eta: ArrayLike, *, with_jacobian: bool = False
) -> IKSolution:
    """Inverse kinematics, knee-down branch, with reachability and (optionally) the Jacobian.

    ``p (..., 3)`` foot points in the hip frame. The Jacobian is built from the IK's own geometric
    intermediates (no further trigonometry), so asking for it costs little. Large inputs are
    processed in cache-sized blocks along the first axis.
    """
    p = np.asarray(p, dtype=float)
    eta_arr = np.asarray(eta, dtype=float)
    lead = np.broadcast_shapes(p.shape[:-1], eta_arr.shape)
    if p.ndim >= 2 and p.shape[0] > _BLOCK and lead == p.shape[:-1]:
        q = np.empty(lead + (3,))
        reason = np.empty(lead, dtype=np.int8)
        J = np.empty(lead + (3, 3)) if with_jacobian else None
        for s in range(0, p.shape[0], _BLOCK):
            blk = _ik_block(p[s : s + _BLOCK], lengths, eta_arr, with_jacobian)
            q[s : s + _BLOCK], reason[s : s + _BLOCK] = blk[0], blk[1]
            if J is not None:
                J[s : s + _BLOCK] = blk[2]
    else:
        q, reason, J = _ik_block(p, lengths, eta_arr, with_jacobian)
    return IKSolution(q=q, reachable=reason == IKReason.OK, reason=reason, jacobian=J)


@dataclass(frozen=True)
class LegGeometry:
    """Intermediates of the IK, shared by :func:`ik` and the workspace map (all shaped ``(...)``).

    ``c1, s1`` = cos, sin θ1; ``c2, s2`` = cos, sin θ2; ``A`` = cos(θ3 + π) (θ3 = arccos A − π);
    ``xp`` = x' = r − l1; ``r`` = horizontal distance hip → foot. Unreachable entries hold
    arbitrary finite or NaN values; ``reason`` says which.
    """

    ex: np.ndarray
    y: np.ndarray
    z: np.ndarray
    r: np.ndarray
    xp: np.ndarray
    D: np.ndarray
    A: np.ndarray
    B: np.ndarray
    sb: np.ndarray
    reason: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        return self.reason == IKReason.OK

    def cos_sin_theta2(self) -> tuple[np.ndarray, np.ndarray]:
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_D = 1.0 / self.D
        ca, sa = self.xp * inv_D, self.z * inv_D
        return ca * self.B - sa * self.sb, sa * self.B + ca * self.sb


def leg_geometry(p: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> LegGeometry:
    """Reachability and the IK's geometric intermediates for foot points ``p (..., 3)``."""
    l1, l2, l3 = (float(v) for v in lengths)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    ex = eta * x
    r = np.sqrt(x * x + y * y)
    xp = r - l1
    D2 = xp * xp + z * z
    D = np.sqrt(D2)
    too_far = D > l2 + l3
    too_close = D < abs(l2 - l3)
    behind = ex <= 0.0
    reason = np.array(too_far, dtype=np.int8)
    reason[too_close] = IKReason.TOO_CLOSE
    reason[behind] = IKReason.BEHIND_HIP
    # Points exactly on the boundary are reachable; round-off may put the cosines just past ±1.
    with np.errstate(divide="ignore", invalid="ignore"):
        A = np.clip((l2 * l2 + l3 * l3 - D2) * (0.5 / (l2 * l3)), -1.0, 1.0)
        B = np.clip((l2 * l2 - l3 * l3 + D2) / (2.0 * l2 * D), -1.0, 1.0)
    sb = np.sqrt(1.0 - B * B)
    return LegGeometry(ex, y, z, r, xp, D, A, B, sb, reason)


def _ik_block(
    p: np.ndarray, lengths: np.ndarray, eta: np.ndarray, with_jacobian: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    g = leg_geometry(p, lengths, eta)
    l2 = float(lengths[1])
    nan = np.where(g.reachable, 0.0, np.nan)  # planted in every output where unreachable
    with np.errstate(invalid="ignore"):
        yn = g.y + nan
        q = np.empty(np.shape(g.ex) + (3,))
        q[..., 0] = np.arctan2(yn, g.ex)
        t2 = np.arctan2(g.z, g.xp) + np.arccos(g.B)
        q[..., 1] = np.where(t2 > np.pi, t2 - 2.0 * np.pi, t2) + nan  # θ2 in (−π, π]
        q[..., 2] = np.arccos(g.A) - np.pi + nan

    J = None
    if with_jacobian:
        c2, s2 = g.cos_sin_theta2()
        l3c23 = g.xp - l2 * c2  # l2 c2 + l3 c23 = x'
        l3s23 = g.z - l2 * s2  # l2 s2 + l3 s23 = z
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_r = 1.0 / g.r
        ux, uy = eta * g.ex * inv_r, g.y * inv_r  # η cos θ1, sin θ1
        J = np.empty(np.shape(g.ex) + (3, 3))
        J[..., 0, 0] = -eta * yn
        J[..., 0, 1] = -g.z * ux
        J[..., 0, 2] = -l3s23 * ux
        J[..., 1, 0] = g.ex + nan
        J[..., 1, 1] = -g.z * uy
        J[..., 1, 2] = -l3s23 * uy
        J[..., 2, 0] = 0.0
        J[..., 2, 1] = g.xp
        J[..., 2, 2] = l3c23 + nan
    return q, g.reason, J


def ik_paper_literal(p: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """The paper's IK exactly as printed (θ2 = arccos(…) − atan2(z, x')). **Wrong**: kept only so
    that a test can show it fails the FK round trip. ``p (..., 3)`` → ``(..., 3)``."""
    l1, l2, l3 = lengths
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    xp = np.hypot(x, y) - l1
    D = np.hypot(xp, z)
    q = np.empty(p.shape)
    q[..., 0] = np.arctan2(y, eta * x)
    q[..., 1] = np.arccos((l2**2 + D**2 - l3**2) / (2 * l2 * D)) - np.arctan2(z, xp)
    q[..., 2] = np.arccos((l2**2 + l3**2 - D**2) / (2 * l2 * l3)) - np.pi
    return q


def manipulability(J: np.ndarray) -> np.ndarray:
    """sqrt(det(J Jᵀ)) = |det J| for square J. ``(..., 3, 3)`` → ``(...)``."""
    return np.abs(np.linalg.det(J))


def condition_number(J: np.ndarray) -> np.ndarray:
    """2-norm condition number σ_max/σ_min (inf when singular). ``(..., 3, 3)`` → ``(...)``."""
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        return s[..., 0] / s[..., -1]
