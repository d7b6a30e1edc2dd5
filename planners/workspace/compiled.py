"""The grid kernel of :class:`~planners.workspace.grid.PoseChecker` compiled with numba: the same
tests, in the same order, on the same intermediates, over chunks of poses.

Each chunk of ``_CHUNK`` poses is copied into ``(9, chunk)`` and ``(3, chunk)`` scratch rows and
every leg's tests then run as straight loops over the chunk without branches, which LLVM turns
into SIMD code; the body clearance is the point test of :func:`planners.clearance.clearance_fails`
(edge by edge over the chunk). The kernel covers the common case, which
:meth:`PoseChecker.compiled_applies` decides: every hip on or inside every edge line of the body
outline and a link radius of at least ``_TOUCH``; elsewhere the numpy form runs. Tests require
both forms to give the same codes, bit for bit.

numba is imported by the compiled modules only (this one and :mod:`planners.joint_pass`), so
``import planners`` stays light; functions are cached on disk (numba's cache: next to this
file, or the user's cache directory where that is read-only), so a process after the first
loads them in milliseconds instead of compiling.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from ..clearance import _TOUCH

_CHUNK = 256  # poses per chunk: the scratch rows stay in L1
_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def _load_chunk(p: Any, R: Any, s: int, n: int, Rm: Any, P: Any) -> None:
    for j in range(n):
        for a in range(3):
            P[a, j] = p[s + j, a]
            for b in range(3):
                Rm[3 * a + b, j] = R[s + j, a, b]


@_jit
def _leg_tests(k: int, n: int, Rm: Any, P: Any, c: Any, sc: Any, bits: Any) -> None:
    """One leg's tests over the chunk into ``bits``; its clearance inputs go to ``sc`` rows
    (u_x, u_y, d_near + touch, coxa candidate, links candidate). ``c`` holds the leg's
    constants (:meth:`PoseChecker._leg_rows`)."""
    fx, fy, fz, hx, hy, hz, ek = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    cm0, sm0, ch0, cm1, sm1, ch1 = c[7], c[8], c[9], c[10], c[11], c[12]
    lo, hi, l1, l2 = c[13], c[14], c[15], c[16]
    reach_lo, reach_hi, c_lo, s23 = c[17], c[18], c[19], c[20]
    half_inv_l2, half_inv_l23, sing2 = c[21], c[22], c[23]
    for j in range(n):
        f0 = fx - P[0, j]
        f1 = fy - P[1, j]
        f2 = fz - P[2, j]
        x = Rm[0, j] * f0 + Rm[3, j] * f1 + Rm[6, j] * f2 - hx
        y = Rm[1, j] * f0 + Rm[4, j] * f1 + Rm[7, j] * f2 - hy
        z = Rm[2, j] * f0 + Rm[5, j] * f1 + Rm[8, j] * f2 - hz
        r2 = x * x + y * y
        r = math.sqrt(r2)
        xp = r - l1
        D2 = xp * xp + z * z
        BD = (c_lo + D2) * half_inv_l2
        sbD = math.sqrt(max(D2 - BD * BD, 0.0))
        cos2 = xp * (BD * cm1 + sbD * sm1) + z * (BD * sm1 - sbD * cm1)
        A = (s23 - D2) * half_inv_l23
        inv_r = 1.0 / r
        c2 = (xp * BD - z * sbD) / D2
        r_knee = l1 + l2 * c2
        d_near = min(min(r_knee, r), l1)
        d_far = max(max(r_knee, r), l1)
        seen = r > 0.0
        sc[0, j] = x * inv_r
        sc[1, j] = y * inv_r
        sc[2, j] = d_near + _TOUCH
        sc[3, j] = (l1 > _TOUCH) & seen
        sc[4, j] = (d_far - d_near > _TOUCH) & seen
        b = np.uint64(ek * x * cm0 + y * sm0 < ch0 * r) << np.uint64(1)
        b |= np.uint64(cos2 < ch1 * D2) << np.uint64(2)
        b |= np.uint64((D2 < lo) | (D2 > hi)) << np.uint64(3)
        b |= np.uint64((d_near < 0.0) & (d_far >= _TOUCH) & seen) << np.uint64(4)
        b |= np.uint64(r2 * (1.0 - A * A) < sing2) << np.uint64(5)
        unreachable = (D2 > reach_hi) | (D2 < reach_lo)
        bits[j] = np.uint64(1) if unreachable else b


@_jit
def _clearance(k: int, n: int, edges: Any, a_hip: Any, radius: float, sc: Any) -> None:
    """Narrow the coxa and links candidates of ``sc`` edge by edge: a point strictly inside
    every edge line (the outline; offset by the radius for the links) hits."""
    for e in range(edges.shape[0]):
        nx, ny = edges[e, 0], edges[e, 1]
        a = a_hip[k, e]
        ar = a + radius
        # within touch of an edge line and parallel to it counts as outside
        a_far = not (0.0 < a <= _TOUCH)
        ar_far = not (0.0 < ar <= _TOUCH)
        for j in range(n):
            b = nx * sc[0, j] + ny * sc[1, j]
            sc[3, j] = sc[3, j] * ((a + _TOUCH * b > 0.0) & ((b != 0.0) | a_far))
            sc[4, j] = sc[4, j] * ((ar + sc[2, j] * b > 0.0) & ((b != 0.0) | ar_far))


@_jit
def _stability(n: int, Rm: Any, P: Any, com: Any, hull: Any, floor: float, code: Any) -> None:
    for j in range(n):
        x = P[0, j] + Rm[0, j] * com[0] + Rm[1, j] * com[1] + Rm[2, j] * com[2]
        y = P[1, j] + Rm[3, j] * com[0] + Rm[4, j] * com[1] + Rm[5, j] * com[2]
        d = np.inf
        for e in range(hull.shape[0]):
            d = min(d, x * hull[e, 0] + y * hull[e, 1] + hull[e, 2])
        if not d >= floor:
            code[j] |= np.uint64(1) << np.uint64(36)


@_jit
def codes(
    p: Any,
    R: Any,
    legs: Any,
    bit_base: Any,
    edges: Any,
    a_hip: Any,
    radius: float,
    com: Any,
    hull: Any,
    floor: float,
    out: Any,
) -> None:
    """Failure codes of poses ``p (N, 3)``, ``R (N, 3, 3)`` into ``out (N,)`` uint64: ``legs
    (m, 24)`` the legs' constants (:meth:`PoseChecker._leg_rows`), ``edges (e, 3)`` the
    outline's inward edge lines and ``a_hip (m, e)`` each hip's distance to them; the stability
    bit from the margin of the CoM to the ``hull (h, 3)`` edge lines against ``floor`` (no hull
    rows: left to the caller)."""
    Rm = np.empty((9, _CHUNK))
    P = np.empty((3, _CHUNK))
    sc = np.empty((5, _CHUNK))
    bits = np.empty(_CHUNK, np.uint64)
    code = np.empty(_CHUNK, np.uint64)
    for s in range(0, p.shape[0], _CHUNK):
        n = min(_CHUNK, p.shape[0] - s)
        _load_chunk(p, R, s, n, Rm, P)
        code[:n] = 0
        for k in range(legs.shape[0]):
            _leg_tests(k, n, Rm, P, legs[k], sc, bits)
            _clearance(k, n, edges, a_hip, radius, sc)
            shift = np.uint64(bit_base[k])
            for j in range(n):
                hit = (bits[j] != 1) & ((sc[3, j] != 0.0) | (sc[4, j] != 0.0))
                code[j] |= (bits[j] | (np.uint64(hit) << np.uint64(4))) << shift
        if hull.shape[0]:
            _stability(n, Rm, P, com, hull, floor, code)
        out[s : s + n] = code[:n]
