"""The joint pass compiled with numba: body motion → each support leg's q, J, q̇ and q̈, in one
loop over samples and legs (:func:`planners.trajectory.map_body_motion` calls it); and the
support torques of stacked body motions (:func:`planners.statics.support_torques` calls it).

The same formulas as the numpy form, in the same order: the foot in the hip frame
(:func:`planners.pose.feet_hip_from_pose`), the IK's algebraic solution and Jacobian
(:func:`planners.kinematics.ik`), and the rates and accelerations by the leg's structure
(:func:`planners.pose.joint_rates_and_accelerations`). A leg that cannot reach its foot gets
NaN angles, rates and accelerations and the identity as its Jacobian, as in the numpy form.
The support torques follow :mod:`planners.statics` the same way. Tests require both forms to
agree to rounding on every output.

numba is imported here and in :mod:`planners.workspace.compiled` only; functions are cached on
disk, so a process after the first loads them instead of compiling them.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def _leg(
    x: float, y: float, z: float, eta: float, L: Any, out_q: Any, out_J: Any, trig: Any
) -> int:
    """IK of one foot point (hip frame) into ``out_q (3,)``, ``out_J (3, 3)`` and ``trig (7,)``
    (c1, s1, c2, s2, c23, s23, r); returns the :class:`~planners.kinematics.IKReason` code."""
    l1, l2, l3 = L[0], L[1], L[2]
    ex = eta * x
    r = math.sqrt(x * x + y * y)
    xp = r - l1
    D2 = xp * xp + z * z
    D = math.sqrt(D2)
    reason = 2 if D < abs(l2 - l3) else (1 if D > l2 + l3 else 0)
    if reason:
        return reason
    A = min(max((l2 * l2 + l3 * l3 - D2) * (0.5 / (l2 * l3)), -1.0), 1.0)
    B = min(max((l2 * l2 - l3 * l3 + D2) / (2.0 * l2 * D), -1.0), 1.0)
    sb = math.sqrt(1.0 - B * B)
    y = y + 0.0  # −0 → +0, as the numpy form's NaN mask (+ 0.0) does: atan2's sign follows it
    out_q[0] = math.atan2(y, ex)
    t2 = math.atan2(z, xp) + math.acos(B)
    out_q[1] = (t2 - 2.0 * math.pi if t2 > math.pi else t2) + 0.0
    out_q[2] = math.acos(A) - math.pi + 0.0
    inv_D = 1.0 / D
    ca, sa = xp * inv_D, z * inv_D
    c2, s2 = ca * B - sa * sb, sa * B + ca * sb
    l3c23, l3s23 = xp - l2 * c2 + 0.0, z - l2 * s2
    inv_r = 1.0 / r
    ux, uy = x * inv_r, y * inv_r
    out_J[0, 0], out_J[0, 1], out_J[0, 2] = -eta * y, -z * ux, -l3s23 * ux
    out_J[1, 0], out_J[1, 1], out_J[1, 2] = ex + 0.0, -z * uy, -l3s23 * uy
    out_J[2, 0], out_J[2, 1], out_J[2, 2] = 0.0, xp, l3c23
    trig[0], trig[1], trig[2], trig[3] = eta * ux, uy, c2, s2
    trig[4], trig[5], trig[6] = l3c23 * (1.0 / l3), l3s23 * (1.0 / l3), r
    return 0


@_jit
def _solve(trig: Any, L: Any, eta: float, bx: float, by: float, bz: float, out: Any) -> None:
    """``J w = b`` by the leg's structure (:func:`planners.kinematics.leg_solve`)."""
    c1, s1, c2, s2, c23, s23, r = trig[0], trig[1], trig[2], trig[3], trig[4], trig[5], trig[6]
    l2, l3 = L[1], L[2]
    es1 = eta * s1
    dr2, dr3 = -l2 * s2 - l3 * s23, -l3 * s23
    zr3 = l3 * c23
    zr2 = l2 * c2 + zr3
    out[0] = (c1 * by - es1 * bx) / r
    rdot = eta * c1 * bx + s1 * by
    inv_det = 1.0 / (dr2 * zr3 - dr3 * zr2)
    out[1] = (zr3 * rdot - dr3 * bz) * inv_det
    out[2] = (dr2 * bz - zr2 * rdot) * inv_det


@_jit
def _bias(trig: Any, L: Any, eta: float, w: Any, out: Any) -> None:
    """J̇ q̇ for rates ``w (3,)`` (:func:`planners.kinematics.bias_components`)."""
    c1, s1, c2, s2, c23, s23, r = trig[0], trig[1], trig[2], trig[3], trig[4], trig[5], trig[6]
    l2, l3 = L[1], L[2]
    w1, w2, w3 = w[0], w[1], w[2]
    w23 = w2 + w3
    a2, a23 = l2 * w2, l3 * w23
    rd = -(a2 * s2 + a23 * s23)
    rdd = -(a2 * w2 * c2 + a23 * w23 * c23)
    w1r = w1 * w1 * r
    w1rd = 2.0 * w1 * rd
    out[0] = eta * (-c1 * w1r - s1 * w1rd + c1 * rdd)
    out[1] = -s1 * w1r + c1 * w1rd + s1 * rdd
    out[2] = -(a2 * w2 * s2 + a23 * w23 * s23)


@_jit
def _to_body(R: Any, i: int, v: Any, out: Any) -> None:
    for k in range(3):
        out[k] = R[i, 0, k] * v[i, 0] + R[i, 1, k] * v[i, 1] + R[i, 2, k] * v[i, 2]


@_jit
def _cross(a: Any, b: Any, k: int) -> float:
    i, j = (k + 1) % 3, (k + 2) % 3
    return a[i] * b[j] - a[j] * b[i]


@_jit
def joint_pass(
    P: Any,
    V: Any,
    A: Any,
    R: Any,
    W: Any,
    WD: Any,
    feet: Any,
    hip: Any,
    eta: Any,
    L: Any,
    q: Any,
    qd: Any,
    qdd: Any,
    J: Any,
    reason: Any,
) -> None:
    """Body motion ``P, V, A, W, WD (n, 3)`` (world frame), ``R (n, 3, 3)``; planted feet
    ``feet (m, 3)`` (world), hip mounts ``hip (m, 3)`` (body), ``eta (m,)``, link lengths
    ``L (3,)`` → ``q, qd, qdd (n, m, 3)``, ``J (n, m, 3, 3)``, ``reason (n, m)`` int8."""
    w, vb, wd, ab = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    lin, c, cd, b = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    trig = np.empty(7)
    for i in range(P.shape[0]):
        _to_body(R, i, W, w)
        _to_body(R, i, V, vb)
        _to_body(R, i, WD, wd)
        _to_body(R, i, A, ab)
        for k in range(3):
            lin[k] = ab[k] - _cross(w, vb, k)
        for g in range(feet.shape[0]):
            r0, r1, r2 = feet[g, 0] - P[i, 0], feet[g, 1] - P[i, 1], feet[g, 2] - P[i, 2]
            for k in range(3):
                c[k] = R[i, 0, k] * r0 + R[i, 1, k] * r1 + R[i, 2, k] * r2
            code = _leg(c[0] - hip[g, 0], c[1] - hip[g, 1], c[2] - hip[g, 2], eta[g], L,
                        q[i, g], J[i, g], trig)  # fmt: skip
            reason[i, g] = code
            if code:
                q[i, g, :] = np.nan
                qd[i, g, :] = np.nan
                qdd[i, g, :] = np.nan
                J[i, g, :, :] = 0.0
                for k in range(3):
                    J[i, g, k, k] = 1.0
                continue
            for k in range(3):
                cd[k] = -(vb[k] + _cross(w, c, k))
            _solve(trig, L, eta[g], cd[0], cd[1], cd[2], qd[i, g])
            _bias(trig, L, eta[g], qd[i, g], b)
            for k in range(3):
                b[k] = -(lin[k] + _cross(wd, c, k) + _cross(w, cd, k)) - b[k]
            _solve(trig, L, eta[g], b[0], b[1], b[2], qdd[i, g])


@_jit
def support_torques(
    P: Any,
    R: Any,
    A: Any,
    W: Any,
    WD: Any,
    J: Any,
    com: Any,
    inertia: Any,
    consts: Any,
    feet: Any,
    K_inv: Any,
    tau: Any,
    fz: Any,
) -> None:
    """Joint torques ``tau (k, m, 3)`` and normal forces ``fz (k, m)`` of the minimum-norm foot
    forces of the body's Newton–Euler wrench (:mod:`planners.statics`) for body motions
    ``A, W, WD (k, 3)`` at the poses ``P (n, 3)``, ``R (n, 3, 3)`` and leg Jacobians
    ``J (n, m, 3, 3)`` of sample ``i % n`` (so one pose serves several motions);
    ``com (3,)`` and ``inertia (3, 3)`` body frame, ``consts`` = (mass, gravity), ``feet (m, 3)``
    world, ``K_inv (3, 3)`` the inverse of the distribution's K."""
    n, m = P.shape[0], feet.shape[0]
    mass, g = consts[0], consts[1]
    centre = np.zeros(3)
    for f in range(m):
        for a in range(3):
            centre[a] += feet[f, a]
    centre /= m
    work = np.empty((11, 3))
    r, c_dd, F, Iwd, L, M = work[0], work[1], work[2], work[3], work[4], work[5]
    d, rhs, mu, fw, fb = work[6], work[7], work[8], work[9], work[10]
    IR = np.empty((3, 3))
    for i in range(A.shape[0]):
        s = i % n
        for a in range(3):
            r[a] = R[s, a, 0] * com[0] + R[s, a, 1] * com[1] + R[s, a, 2] * com[2]
        for a in range(3):
            c_dd[a] = (
                A[i, a]
                + _cross(WD[i], r, a)
                + (
                    W[i, (a + 1) % 3] * _cross(W[i], r, (a + 2) % 3)
                    - W[i, (a + 2) % 3] * _cross(W[i], r, (a + 1) % 3)
                )
            )
        for a in range(3):
            F[a] = mass * (c_dd[a] + (g if a == 2 else 0.0))
        # I_w = R I Rᵀ, L = I_w ω, M = I_w ω̇ + ω × L
        for a in range(3):
            for b in range(3):
                IR[a, b] = R[s, a, 0] * inertia[0, b] + R[s, a, 1] * inertia[1, b]
                IR[a, b] += R[s, a, 2] * inertia[2, b]
        for a in range(3):
            acc_l, acc_m = 0.0, 0.0
            for b in range(3):
                Iab = IR[a, 0] * R[s, b, 0] + IR[a, 1] * R[s, b, 1] + IR[a, 2] * R[s, b, 2]
                acc_l += Iab * W[i, b]
                acc_m += Iab * WD[i, b]
            L[a], Iwd[a] = acc_l, acc_m  # I_w ω, I_w ω̇
        for a in range(3):
            M[a] = Iwd[a] + _cross(W[i], L, a)
            d[a] = centre[a] - (P[s, a] + r[a])
        for a in range(3):
            rhs[a] = M[a] - _cross(d, F, a)
        for a in range(3):
            mu[a] = K_inv[a, 0] * rhs[0] + K_inv[a, 1] * rhs[1] + K_inv[a, 2] * rhs[2]
        for f in range(m):
            for a in range(3):
                b1, b2 = (a + 1) % 3, (a + 2) % 3
                fw[a] = F[a] / m + (
                    mu[b1] * (feet[f, b2] - centre[b2]) - mu[b2] * (feet[f, b1] - centre[b1])
                )
            fz[i, f] = fw[2]
            for a in range(3):
                fb[a] = R[s, 0, a] * fw[0] + R[s, 1, a] * fw[1] + R[s, 2, a] * fw[2]
            for k in range(3):
                tau[i, f, k] = -(
                    J[s, f, 0, k] * fb[0] + J[s, f, 1, k] * fb[1] + J[s, f, 2, k] * fb[2]
                )
