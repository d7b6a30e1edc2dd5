"""The verifier's per-leg passes compiled with numba (:mod:`planners.verify_legs` calls them):
the reachability of the sampled pose by IK with the body clearance, and the Jacobian, foot
drift and manipulability of the sampled q.

The same formulas as the numpy form: the pose's reach tests of
:func:`planners.kinematics.leg_geometry` and the point test of
:func:`planners.clearance.clearance_fails`; from q its trigonometry
(:func:`planners.kinematics.leg_trig`), the Jacobian
(:func:`~planners.kinematics.jacobian_from_trig`), the FK replay through the pose and the
normalised manipulability. NaN q gives NaN outputs, as in the numpy form. Tests require both
forms to agree (reasons exactly, numbers to rounding).

numba is imported by the compiled modules only; functions are cached on disk.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from .clearance import _TOUCH

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def _strictly_inside(a: float, b: float, d: float) -> bool:
    """:func:`planners.clearance._strictly_inside` for one point and one edge line."""
    return (a + d * b > 0.0) & ((b != 0.0) | (not (0.0 < a <= _TOUCH)))


@_jit
def _hits(x: float, y: float, c2: float, L: Any, edges: Any, a_hip: Any, radius: float) -> bool:
    """The clearance point test of one reachable leg (hip-frame foot ``x, y``; ``a_hip (e,)``
    its hip's distance to each edge line), for a hip on or inside every edge line and a link
    radius of at least the touch tolerance."""
    l1, l2 = L[0], L[1]
    r = math.sqrt(x * x + y * y)
    ux, uy = x / r, y / r
    if not (math.isfinite(ux) and math.isfinite(uy)):
        return False
    r_knee = l1 + l2 * c2
    d_near, d_far = min(min(r_knee, r), l1), max(max(r_knee, r), l1)
    if d_near < 0.0 and d_far >= _TOUCH:
        return True  # a link through the hip, which lies ≥ radius inside the offset outline
    coxa, links = l1 > _TOUCH, d_far - d_near > _TOUCH
    d_links = d_near + _TOUCH
    for e in range(edges.shape[0]):
        b = edges[e, 0] * ux + edges[e, 1] * uy
        coxa = coxa & _strictly_inside(a_hip[e], b, _TOUCH)
        links = links & _strictly_inside(a_hip[e] + radius, b, d_links)
    return coxa | links


@_jit
def pose_reach(
    P: Any,
    R: Any,
    feet: Any,
    hip: Any,
    eta: Any,
    L: Any,
    edges: Any,
    a_hip: Any,
    radius: float,
    reason: Any,
) -> None:
    """IK reasons ``reason (n, m)`` int8 (:class:`~planners.kinematics.IKReason`) of the poses
    ``P (n, 3)``, ``R (n, 3, 3)`` (world) for planted feet ``feet (m, 3)`` (world), hips
    ``hip (m, 3)`` (body), ``eta (m,)``, ``L (3,)``; the body clearance (code 3) against the
    outline's inward ``edges (e, 3)``, ``a_hip (m, e)`` each hip's distance to them. The
    clearance reads cos θ2 of the IK solution, found algebraically as the IK's Jacobian does
    (:meth:`planners.kinematics.LegGeometry.cos_sin_theta2`)."""
    l1, l2, l3 = L[0], L[1], L[2]
    far, close = l2 + l3, abs(l2 - l3)
    for i in range(P.shape[0]):
        for g in range(feet.shape[0]):
            r0, r1, r2 = feet[g, 0] - P[i, 0], feet[g, 1] - P[i, 1], feet[g, 2] - P[i, 2]
            x = R[i, 0, 0] * r0 + R[i, 1, 0] * r1 + R[i, 2, 0] * r2 - hip[g, 0]
            y = R[i, 0, 1] * r0 + R[i, 1, 1] * r1 + R[i, 2, 1] * r2 - hip[g, 1]
            z = R[i, 0, 2] * r0 + R[i, 1, 2] * r1 + R[i, 2, 2] * r2 - hip[g, 2]
            xp = math.sqrt(x * x + y * y) - l1
            D2 = xp * xp + z * z
            D = math.sqrt(D2)
            code = 2 if D < close else (1 if D > far else 0)
            if code == 0:
                B = min(max((l2 * l2 - l3 * l3 + D2) / (2.0 * l2 * D), -1.0), 1.0)
                c2 = (xp * B - z * math.sqrt(1.0 - B * B)) / D
                if _hits(x, y, c2, L, edges, a_hip[g], radius):
                    code = 3
            reason[i, g] = code


@_jit
def q_legs(
    q: Any, P: Any, R: Any, feet: Any, hip: Any, eta: Any, L: Any, J: Any, drift: Any, w: Any
) -> None:
    """From joint angles ``q (n, m, 3)`` at the poses ``P (n, 3)``, ``R (n, 3, 3)``: the leg
    Jacobians ``J (n, m, 3, 3)`` (hip frame), each planted foot's distance ``drift (n, m)`` (m)
    from ``feet (m, 3)`` (world) after the FK replay through the pose (hips ``hip (m, 3)``,
    body frame), and the normalised manipulability ``w (n, m)``."""
    l1, l2, l3 = L[0], L[1], L[2]
    total = l1 + l2 + l3
    v = np.empty(3)
    for i in range(q.shape[0]):
        for g in range(q.shape[1]):
            e = eta[g]
            t23 = q[i, g, 1] + q[i, g, 2]
            c1, s1 = math.cos(q[i, g, 0]), math.sin(q[i, g, 0])
            c2, s2 = math.cos(q[i, g, 1]), math.sin(q[i, g, 1])
            c23, s23 = math.cos(t23), math.sin(t23)
            r = l1 + l2 * c2 + l3 * c23
            dr2, dr3 = -l2 * s2 - l3 * s23, -l3 * s23
            ec1 = e * c1
            J[i, g, 0, 0], J[i, g, 0, 1], J[i, g, 0, 2] = -e * s1 * r, ec1 * dr2, ec1 * dr3
            J[i, g, 1, 0], J[i, g, 1, 1], J[i, g, 1, 2] = c1 * r, s1 * dr2, s1 * dr3
            J[i, g, 2, 0], J[i, g, 2, 1], J[i, g, 2, 2] = 0.0, l2 * c2 + l3 * c23, l3 * c23
            v[0] = hip[g, 0] + ec1 * r
            v[1] = hip[g, 1] + s1 * r
            v[2] = hip[g, 2] + (l2 * s2 + l3 * s23)
            d2 = 0.0
            for a in range(3):
                p = P[i, a] + (R[i, a, 0] * v[0] + R[i, a, 1] * v[1] + R[i, a, 2] * v[2])
                d2 += (p - feet[g, a]) ** 2
            drift[i, g] = math.sqrt(d2)
            w[i, g] = abs(r) / total * abs(math.sin(q[i, g, 2]))


@_jit
def smooth_consistency(
    t: Any, q: Any, qd: Any, qdd: Any, tol_v: Any, tol_a: Any, h0: float, h0_sq: float, out: Any
) -> None:
    """The consistency check of a smooth motion on a uniform grid in one pass, as
    :func:`planners.consistency.consistency` computes it: at samples ``t (n,)`` (n ≥ 3) of
    ``q, qd, qdd (n, m, 3)``, with tolerances ``tol_v, tol_a (3,)`` and the grid's first step
    ``h0`` (its square ``h0_sq``), fills ``out (4, n, m, 3)`` with the ratio, the residual that
    sets it, its tolerance and the margin. The velocity level's residual of interval k sits at
    sample k (the last sample's is 0), the acceleration level's at the interior samples."""
    n, m = q.shape[0], q.shape[1]
    for k in range(n):
        h = t[k + 1] - t[k] if k < n - 1 else 1.0
        for g in range(m):
            for j in range(3):
                rv_raw = 0.0
                if k < n - 1:
                    corr = h * (qdd[k + 1, g, j] - qdd[k, g, j]) / 12.0
                    dq = (q[k + 1, g, j] - q[k, g, j]) / h
                    rv_raw = dq - 0.5 * (qd[k + 1, g, j] + qd[k, g, j]) + corr
                ra_raw = 0.0
                if 0 < k < n - 1:
                    d2 = q[k + 1, g, j] - 2.0 * q[k, g, j] + q[k - 1, g, j]
                    est = 2.0 * d2 / h0_sq - (qd[k + 1, g, j] - qd[k - 1, g, j]) / (2.0 * h0)
                    ra_raw = qdd[k, g, j] - est
                rv, ra = abs(rv_raw) / tol_v[j], abs(ra_raw) / tol_a[j]
                use_v = rv >= ra
                value = rv_raw if use_v else ra_raw
                limit = tol_v[j] if use_v else tol_a[j]
                out[0, k, g, j] = rv if rv != rv else (ra if ra != ra or ra > rv else rv)
                out[1, k, g, j] = value
                out[2, k, g, j] = limit
                out[3, k, g, j] = limit - abs(value)


@_jit
def jerk_peak(t: Any, qdd: Any, limit: Any) -> float:
    """The largest |q⃛| / limit of the numerical jerk of ``qdd (n, m, 3)`` at samples ``t (n,)``
    (n ≥ 3), ``limit (3,)`` per joint type: ``np.gradient(qdd, t, axis=0, edge_order=2)`` term
    by term, uniform spacing (every step equal) as numpy's own branch for it; NaN once any
    share is NaN, as np.max."""
    n, m = qdd.shape[0], qdd.shape[1]
    h0 = t[1] - t[0]
    uniform = True
    for i in range(1, n - 1):
        if t[i + 1] - t[i] != h0:
            uniform = False
    peak = 0.0
    for i in range(n):
        if i == 0:
            k, dx1, dx2 = 0, t[1] - t[0], t[2] - t[1]
            if uniform:
                a, b, c = -1.5 / h0, 2.0 / h0, -0.5 / h0
            else:
                a = -(2.0 * dx1 + dx2) / (dx1 * (dx1 + dx2))
                b = (dx1 + dx2) / (dx1 * dx2)
                c = -dx1 / (dx2 * (dx1 + dx2))
        elif i == n - 1:
            k, dx1, dx2 = n - 3, t[n - 2] - t[n - 3], t[n - 1] - t[n - 2]
            if uniform:
                a, b, c = 0.5 / h0, -2.0 / h0, 1.5 / h0
            else:
                a = dx2 / (dx1 * (dx1 + dx2))
                b = -(dx2 + dx1) / (dx1 * dx2)
                c = (2.0 * dx2 + dx1) / (dx2 * (dx1 + dx2))
        else:
            k, dx1, dx2 = i - 1, t[i] - t[i - 1], t[i + 1] - t[i]
            a = -dx2 / (dx1 * (dx1 + dx2))
            b = (dx2 - dx1) / (dx1 * dx2)
            c = dx1 / (dx2 * (dx1 + dx2))
        for g in range(m):
            for j in range(3):
                if uniform and 0 < i < n - 1:
                    x = (qdd[i + 1, g, j] - qdd[i - 1, g, j]) / (2.0 * h0)
                else:
                    x = a * qdd[k, g, j] + b * qdd[k + 1, g, j] + c * qdd[k + 2, g, j]
                r = abs(x) / limit[j]
                if r != r:
                    return math.nan
                peak = r if r > peak else peak
    return peak
