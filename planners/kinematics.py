"""Leg kinematics of the 3R hexapod leg (docs/mathematics.md), vectorised over any leading shape.

All functions take joint angles ``q`` shaped ``(..., 3)`` (θ1 coxa, θ2 femur, θ3 tibia, rad) and
foot points shaped ``(..., 3)`` in the hip frame Gi (m). ``eta`` broadcasts against the leading
shape: a scalar for one leg, or shape ``(6,)`` for arrays shaped ``(..., 6, 3)``.

Inverse kinematics uses the corrected θ2 of docs/mathematics.md (the paper's sign mirrors z) and the
knee-down branch θ3 ∈ [−π, 0].
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .clearance import BodyClearance

ArrayLike = np.ndarray | float


class IKReason(IntEnum):
    """Why inverse kinematics rejected a foot point (0 = reachable)."""

    OK = 0
    TOO_FAR = 1  # D > l2 + l3: the foot is beyond the stretched femur + tibia
    TOO_CLOSE = 2  # D < |l2 - l3|: the foot is inside the folded knee's reach
    BODY_CLEARANCE = 3  # reachable, but a link would hit the body outline (planners.clearance)


IK_REASON_TEXT = {
    IKReason.OK: "reachable",
    IKReason.TOO_FAR: "too far: beyond the stretched leg",
    IKReason.TOO_CLOSE: "too close: inside the folded leg",
    IKReason.BODY_CLEARANCE: "body clearance: a link of the leg would hit the body",
}


@dataclass(frozen=True)
class LegTrig:
    """cos/sin of θ1, θ2, θ2 + θ3 and r = l1 + l2 cos θ2 + l3 cos θ23, all shaped ``(...)``.

    :func:`ik` produces it algebraically (no trigonometric calls); :func:`leg_trig` from angles.
    FK, the Jacobian and J̇q̇ all need exactly these."""

    c1: np.ndarray
    s1: np.ndarray
    c2: np.ndarray
    s2: np.ndarray
    c23: np.ndarray
    s23: np.ndarray
    r: np.ndarray


def leg_trig(q: np.ndarray, lengths: np.ndarray) -> LegTrig:
    """:class:`LegTrig` of joint angles ``q (..., 3)``."""
    t23 = q[..., 1] + q[..., 2]
    c2, c23 = np.cos(q[..., 1]), np.cos(t23)
    r = lengths[0] + lengths[1] * c2 + lengths[2] * c23
    return LegTrig(np.cos(q[..., 0]), np.sin(q[..., 0]), c2, np.sin(q[..., 1]), c23, np.sin(t23), r)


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
    trig: LegTrig | None = None  # with the Jacobian: cos/sin of the solution, found algebraically


def fk(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """Foot position in the hip frame. ``q (..., 3)`` → ``(..., 3)`` metres."""
    return fk_from_trig(leg_trig(q, lengths), lengths, eta)


def fk_from_trig(g: LegTrig, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(g.r.shape, np.shape(eta)) + (3,))
    out[..., 0] = eta * g.c1 * g.r
    out[..., 1] = g.s1 * g.r
    out[..., 2] = lengths[1] * g.s2 + lengths[2] * g.s23
    return out


def jacobian(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """Analytic foot Jacobian ∂(x, y, z)/∂(θ1, θ2, θ3). ``q (..., 3)`` → ``(..., 3, 3)``."""
    return jacobian_from_trig(leg_trig(q, lengths), lengths, eta)


def jacobian_from_trig(g: LegTrig, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    _, l2, l3 = lengths
    dr2 = -l2 * g.s2 - l3 * g.s23
    dr3 = -l3 * g.s23
    J = np.zeros(np.broadcast_shapes(g.r.shape, np.shape(eta)) + (3, 3))
    ec1 = eta * g.c1
    J[..., 0, 0] = -eta * g.s1 * g.r
    J[..., 0, 1] = ec1 * dr2
    J[..., 0, 2] = ec1 * dr3
    J[..., 1, 0] = g.c1 * g.r
    J[..., 1, 1] = g.s1 * dr2
    J[..., 1, 2] = g.s1 * dr3
    J[..., 2, 1] = l2 * g.c2 + l3 * g.c23
    J[..., 2, 2] = l3 * g.c23
    return J


def jacobian_det(q: np.ndarray, lengths: np.ndarray, eta: ArrayLike) -> np.ndarray:
    """det J = −η · r · l2 · l3 · sin θ3. ``q (..., 3)`` → ``(...)``."""
    l1, l2, l3 = lengths
    r = l1 + l2 * np.cos(q[..., 1]) + l3 * np.cos(q[..., 1] + q[..., 2])
    return -eta * r * l2 * l3 * np.sin(q[..., 2])


def fk_bias_acceleration(
    q: np.ndarray | None,
    qd: np.ndarray,
    lengths: np.ndarray,
    eta: ArrayLike,
    trig: LegTrig | None = None,
) -> np.ndarray:
    """The velocity-product term J̇ q̇ of the foot acceleration p̈ = J q̈ + J̇ q̇, hip frame.

    ``q, qd (..., 3)`` → ``(..., 3)`` m/s². Closed form from differentiating the FK twice;
    ``trig`` (from :func:`ik` or :func:`leg_trig`) saves recomputing the trigonometry of q.
    """
    if trig is None and q is None:
        raise TypeError("give q or trig")
    g = trig if trig is not None else leg_trig(q, lengths)  # type: ignore[arg-type]
    out = np.empty(np.broadcast_shapes(qd.shape, np.shape(eta) + (3,)))
    out[..., 0], out[..., 1], out[..., 2] = bias_components(
        qd[..., 0], qd[..., 1], qd[..., 2], g, lengths, eta
    )
    return out


def bias_components(
    w1: np.ndarray, w2: np.ndarray, w3: np.ndarray, g: LegTrig, lengths: np.ndarray, eta: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J̇ q̇ (hip frame, m/s²) by component, for joint rates ``w1, w2, w3 (...)`` at ``g``."""
    _, l2, l3 = lengths
    w23 = w2 + w3
    a2, a23 = l2 * w2, l3 * w23
    rd = -(a2 * g.s2 + a23 * g.s23)
    rdd = -(a2 * w2 * g.c2 + a23 * w23 * g.c23)
    w1r = w1 * w1 * g.r
    w1rd = 2.0 * w1 * rd
    return (
        eta * (-g.c1 * w1r - g.s1 * w1rd + g.c1 * rdd),
        -g.s1 * w1r + g.c1 * w1rd + g.s1 * rdd,
        -(a2 * w2 * g.s2 + a23 * w23 * g.s23),
    )


def leg_solve(
    g: LegTrig,
    lengths: np.ndarray,
    eta: ArrayLike,
    bx: np.ndarray,
    by: np.ndarray,
    bz: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The joint rates ``w`` with ``J w = b`` (hip frame) for the leg at ``g``, by the leg's own
    structure instead of a 3 × 3 solve: p = (η c1 r, s1 r, z) gives θ̇1 = (c1 b_y − η s1 b_x) / r
    and ṙ = η c1 b_x + s1 b_y, then a 2 × 2 system in (θ̇2, θ̇3) of determinant l2 l3 sin θ3.
    Components ``(...)`` in and out; inf/NaN where J is singular (r = 0 or sin θ3 = 0), as for
    :class:`~planners.stack3.Factor3`."""
    _, l2, l3 = lengths
    es1 = eta * g.s1
    dr2, dr3 = -l2 * g.s2 - l3 * g.s23, -l3 * g.s23  # ∂r/∂θ2, ∂r/∂θ3
    zr3 = l3 * g.c23
    zr2 = l2 * g.c2 + zr3  # ∂z/∂θ2 (∂z/∂θ3 = zr3)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        w1 = (g.c1 * by - es1 * bx) / g.r
        rdot = eta * g.c1 * bx + g.s1 * by
        inv_det = 1.0 / (dr2 * zr3 - dr3 * zr2)  # l2 l3 sin θ3
        w2 = (zr3 * rdot - dr3 * bz) * inv_det
        w3 = (dr2 * bz - zr2 * rdot) * inv_det
    return w1, w2, w3


_BLOCK = 2048  # rows per block: temporaries stay in cache (see bench/bench_kinematics.py)


def ik(
    p: np.ndarray,
    lengths: np.ndarray,
    eta: ArrayLike,
    *,
    with_jacobian: bool = False,
    with_trig: bool = False,
    clearance: BodyClearance | None = None,
) -> IKSolution:
    """Inverse kinematics, knee-down branch, with reachability and (optionally) the Jacobian.

    ``p (..., 3)`` foot points in the hip frame. The Jacobian is built from the IK's own geometric
    intermediates (no further trigonometry), so asking for it costs little; ``with_trig`` (which
    implies the Jacobian) adds the solution's :class:`LegTrig`, found the same way. With
    ``clearance`` (legs on the last leading axis of ``p``), a leg whose links would hit the body
    is unreachable too (:attr:`IKReason.BODY_CLEARANCE`). Large inputs are processed in
    cache-sized blocks along the first axis; ``eta`` shaped like the leading axes is sliced
    with them.
    """
    p = np.asarray(p, dtype=float)
    eta_arr = np.asarray(eta, dtype=float)
    lead = np.broadcast_shapes(p.shape[:-1], eta_arr.shape)
    with_jacobian = with_jacobian or with_trig
    if not (p.ndim >= 2 and p.shape[0] > _BLOCK and lead == p.shape[:-1]):
        q, reason, J, trig = _ik_block(p, lengths, eta_arr, with_jacobian, with_trig)
    else:
        per_row = eta_arr.ndim == p.ndim - 1 and eta_arr.shape[0] == p.shape[0]
        q = np.empty(lead + (3,))
        reason = np.empty(lead, dtype=np.int8)
        J = np.empty(lead + (3, 3)) if with_jacobian else None
        tr = [np.empty(lead) for _ in LegTrig.__dataclass_fields__] if with_trig else []
        for s in range(0, p.shape[0], _BLOCK):
            sl = slice(s, s + _BLOCK)
            q_b, reason_b, J_b, trig_b = _ik_block(
                p[sl], lengths, eta_arr[sl] if per_row else eta_arr, with_jacobian, with_trig
            )
            q[sl], reason[sl] = q_b, reason_b
            if J is not None and J_b is not None:
                J[sl] = J_b
            if trig_b is not None:
                for arr, name in zip(tr, LegTrig.__dataclass_fields__, strict=True):
                    arr[sl] = getattr(trig_b, name)
        trig = LegTrig(*tr) if with_trig else None
    if clearance is not None:
        hit = (reason == IKReason.OK) & clearance.fails(p, np.cos(q[..., 1]), lengths)
        if hit.any():
            reason[hit] = IKReason.BODY_CLEARANCE
            q[hit] = np.nan
            if J is not None:
                J[hit] = np.nan
    return IKSolution(q, reason == IKReason.OK, reason, J, trig)


@dataclass(frozen=True)
class LegGeometry:
    """Intermediates of the IK, shared by :func:`ik` and the workspace map (all shaped ``(...)``).

    ``c1, s1`` = cos, sin θ1; ``c2, s2`` = cos, sin θ2; ``A`` = cos(θ3 + π) (θ3 = arccos A − π);
    ``xp`` = x' = r − l1; ``r`` = horizontal distance hip → foot. Unreachable entries hold
    arbitrary finite or NaN values; ``reason`` says which.
    """

    x: np.ndarray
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
    reason = np.array(too_far, dtype=np.int8)
    reason[too_close] = IKReason.TOO_CLOSE
    # Points exactly on the boundary are reachable; round-off may put the cosines just past ±1.
    with np.errstate(divide="ignore", invalid="ignore"):
        A = np.clip((l2 * l2 + l3 * l3 - D2) * (0.5 / (l2 * l3)), -1.0, 1.0)
        B = np.clip((l2 * l2 - l3 * l3 + D2) / (2.0 * l2 * D), -1.0, 1.0)
    sb = np.sqrt(1.0 - B * B)
    return LegGeometry(x, ex, y, z, r, xp, D, A, B, sb, reason)


def _ik_block(
    p: np.ndarray, lengths: np.ndarray, eta: np.ndarray, with_jacobian: bool, with_trig: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, LegTrig | None]:
    g = leg_geometry(p, lengths, eta)
    l2, l3 = float(lengths[1]), float(lengths[2])
    nan = np.where(g.reachable, 0.0, np.nan)  # planted in every output where unreachable
    with np.errstate(invalid="ignore"):
        yn = g.y + nan
        q = np.empty(np.shape(g.ex) + (3,))
        q[..., 0] = np.arctan2(yn, g.ex)
        t2 = np.arctan2(g.z, g.xp) + np.arccos(g.B)
        q[..., 1] = np.where(t2 > np.pi, t2 - 2.0 * np.pi, t2) + nan  # θ2 in (−π, π]
        q[..., 2] = np.arccos(g.A) - np.pi + nan
    if not with_jacobian:
        return q, g.reason, None, None
    c2, s2 = g.cos_sin_theta2()
    l3c23 = g.xp - l2 * c2 + nan  # l2 c2 + l3 c23 = x'
    l3s23 = g.z - l2 * s2  # l2 s2 + l3 s23 = z
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_r = 1.0 / g.r
    ux, uy = g.x * inv_r, yn * inv_r  # η cos θ1, sin θ1
    J = np.empty(np.shape(g.ex) + (3, 3))
    J[..., 0, 0] = -eta * yn
    J[..., 0, 1] = -g.z * ux
    J[..., 0, 2] = -l3s23 * ux
    J[..., 1, 0] = g.ex + nan
    J[..., 1, 1] = -g.z * uy
    J[..., 1, 2] = -l3s23 * uy
    J[..., 2, 0] = 0.0
    J[..., 2, 1] = g.xp
    J[..., 2, 2] = l3c23
    trig = None
    if with_trig:
        trig = LegTrig(eta * ux, uy, c2, s2, l3c23 * (1.0 / l3), l3s23 * (1.0 / l3), g.r)
    return q, g.reason, J, trig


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


def normalised_manipulability(
    q: np.ndarray, lengths: np.ndarray, trig: LegTrig | None = None
) -> np.ndarray:
    """``|det J| / (l2 l3 (l1 + l2 + l3)) = (r / (l1 + l2 + l3)) |sin θ3|`` ∈ [0, 1]: 0 at a
    singularity (foot on the coxa axis, knee straight or folded). ``q (..., 3)`` → ``(...)``;
    ``trig`` of q, if the caller has it, saves recomputing r."""
    g = trig if trig is not None else leg_trig(q, lengths)
    # |r|: r < 0 (foot behind the coxa axis, the other IK branch) is no nearer a singularity
    return np.abs(g.r) / float(np.sum(lengths)) * np.abs(np.sin(q[..., 2]))


def manipulability(J: np.ndarray) -> np.ndarray:
    """sqrt(det(J Jᵀ)) = |det J| for square J. ``(..., 3, 3)`` → ``(...)``."""
    return np.abs(np.linalg.det(J))


def condition_number(J: np.ndarray) -> np.ndarray:
    """2-norm condition number σ_max/σ_min (inf when singular). ``(..., 3, 3)`` → ``(...)``."""
    s = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        return s[..., 0] / s[..., -1]
