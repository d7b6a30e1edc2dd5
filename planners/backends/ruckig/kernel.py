"""A scaling round's peaks compiled with numba: a whole round from rest
(:func:`table_round`, for :func:`planners.backends.ruckig.shares.table_ratios`: its grid
(:func:`round_times`), the profile's states and path point there, and the peaks read off the
straight path's table by :func:`table_peaks`, with the same interpolation and formulas as
:meth:`planners.backends.ruckig.table.PathTable.rates_at`) or from joint rates already sampled
(:func:`rate_peaks`, a moving start's round), with the same ratios as
:func:`planners.backends.ruckig.shares.joint_ratios`, in one pass over samples and joints
instead of a dozen array passes. Tests require the same shares from both forms.

numba is imported by the compiled modules only; the functions are cached on disk.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def _peak(old: float, x: float) -> float:
    """np.max's running maximum: NaN, once seen, stays."""
    if old != old or x != x:
        return math.nan
    return x if x > old else old


@_jit
def _add(
    peaks: Any, limits: Any, jt: int, qd: float, qdd: float, qddd: float, tau: float, tau0: float
) -> None:
    """One joint sample's shares into ``peaks (7,)`` (the six of :func:`table_peaks`, then 1.0
    once a torque share was seen, as np.nanmax needs one)."""
    peaks[0] = _peak(peaks[0], abs(qd) / limits[0, jt])
    peaks[1] = _peak(peaks[1], abs(qdd) / limits[1, jt])
    peaks[2] = _peak(peaks[2], abs(qddd) / limits[2, jt])
    peaks[3] = _peak(peaks[3], abs(tau) / limits[3, jt])
    capacity = limits[4, jt] * (1.0 - abs(qd) / limits[5, jt])
    peaks[4] = _peak(peaks[4], abs(tau) / capacity if capacity > 0 else np.inf)
    rest = abs(tau0)
    room = limits[3, jt] - rest
    if room > 0:
        used = abs(tau) - rest
        x = (used if used > 0.0 or used != used else 0.0) / room
    else:
        x = np.inf
    if x == x:
        peaks[5] = max(peaks[5], x) if peaks[6] else x
        peaks[6] = 1.0


@_jit
def table_peaks(
    rows: Any,
    s: Any,
    sd: Any,
    sdd: Any,
    sddd: Any,
    limits: Any,
    out: Any,
) -> bool:
    """From the table ``rows (N, 6, m, 3)`` at path points ``s`` with rates ``sd, sdd, sddd``
    (``(n,)``) and per joint type ``limits (6, 3)`` (velocity, acceleration, jerk, torque,
    stall torque, no-load speed): ``out (6,)`` the largest |q̇|/v, |q̈|/a, |q⃛|/j, |τ|/τ_max
    (NaN where a sample is NaN, as np.max), torque-speed ratio |τ| / (τ_stall (1 − |q̇|/ω0))
    (inf where the capacity is gone) and torque share max(|τ| − |τ0|, 0) / (τ_max − |τ0|) (inf
    where no room is left at rest; NaN samples left out, as np.nanmax, NaN if all are).
    Returns False where a q̇ or q̈ is not finite (a foot out of reach)."""
    N, m = rows.shape[0], rows.shape[2]
    finite = True
    peaks = np.zeros(7)
    r = np.empty(6)
    for i in range(s.shape[0]):
        u = min(max(s[i], 0.0), 1.0) * (N - 1)
        k = min(int(u), N - 2)
        w = u - k
        a, b, c, e = sd[i], sdd[i], sddd[i], sd[i] * sd[i]
        for g in range(m):
            for jt in range(3):
                for q in range(6):
                    r[q] = (1.0 - w) * rows[k, q, g, jt] + w * rows[k + 1, q, g, jt]
                qd = r[0] * a
                qdd = r[0] * b + r[1] * e
                qddd = r[0] * c + 3.0 * r[1] * a * b + r[2] * e * a
                tau = r[3] + r[4] * b + r[5] * e
                if not (math.isfinite(qd) and math.isfinite(qdd)):
                    finite = False
                _add(peaks, limits, jt, qd, qdd, qddd, tau, r[3])
    out[:5] = peaks[:5]
    out[5] = peaks[5] if peaks[6] else math.nan
    return finite


@_jit
def round_times(t0: Any, T: float, n_round: int, before: float) -> Any:
    """:func:`planners.backends.ruckig.table.round_grid` of the phase starts ``t0 (d, k)``: the
    same sorted, distinct times (an insertion into the uniform grid, which is sorted already:
    numba's sort costs seconds of compiling for a few dozen values)."""
    t = np.empty(n_round + 1 + 2 * t0.size)
    step = T / n_round
    for i in range(n_round + 1):
        t[i] = i * step
    t[n_round] = T
    n = n_round + 1
    for c in range(t0.shape[0]):
        for k in range(t0.shape[1]):
            b = t0[c, k]
            if not (0.0 < b < T):
                continue
            for x in (b, b * (1.0 - before)):
                i = n  # insert x in t[:n] unless it is there
                while i > 0 and t[i - 1] > x:
                    i -= 1
                if i > 0 and t[i - 1] == x:
                    continue
                t[i + 1 : n + 1] = t[i:n].copy()
                t[i] = x
                n += 1
    return t[:n]


@_jit
def table_round(
    t: Any,
    t0: Any,
    j: Any,
    p: Any,
    v: Any,
    a: Any,
    x0: Any,
    delta: Any,
    kk: int,
    tol: float,
    rows: Any,
    limits: Any,
    out: Any,
) -> int:
    """A whole round from rest off the table at the times ``t (n,)`` of its coarse grid
    (:func:`~planners.backends.ruckig.table.round_grid`): the profile's states there
    (:meth:`~planners.backends.ruckig.profile.Profile.states`, the phase arrays ``t0, j, p, v, a
    (d, k)``), the path point and rates read off coordinate ``kk`` (:meth:`PathTable.line
    <planners.backends.ruckig.table.PathTable.line>`, start ``x0`` and move ``delta (d,)``) and
    :func:`table_peaks` of them into ``out (6,)``. Returns 0, 1 where the profile leaves the
    straight line (by more than ``tol`` of the largest move, ``out`` untouched) or 2 where a q̇
    or q̈ is not finite."""
    n, d, nk = t.shape[0], t0.shape[0], t0.shape[1]
    x = np.empty((n, d))
    s, sd, sdd, sddd = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for c in range(d):
        for i in range(n):
            k = 0  # searchsorted(t0[c], t, "right") − 1, clipped to the phases
            while k + 1 < nk and t0[c, k + 1] <= t[i]:
                k += 1
            tau = max(t[i] - t0[c, k], 0.0)
            jc, ac, vc = j[c, k], a[c, k], v[c, k]
            x[i, c] = p[c, k] + tau * (vc + tau * (ac / 2.0 + tau * jc / 6.0))
            if c == kk:
                s[i] = (x[i, c] - x0[c]) / delta[c]
                sd[i] = (vc + tau * (ac + tau * jc / 2.0)) / delta[c]
                sdd[i] = (ac + tau * jc) / delta[c]
                sddd[i] = jc / delta[c]
    off, big = 0.0, 0.0
    for c in range(d):
        big = max(big, abs(delta[c]))
    for i in range(n):
        for c in range(d):
            e = abs(x[i, c] - (x0[c] + s[i] * delta[c]))
            off = e if e > off or e != e else off
    if not off <= tol * big:
        return 1
    return 0 if table_peaks(rows, s, sd, sdd, sddd, limits, out) else 2


@_jit
def rate_peaks(qd: Any, qdd: Any, qddd: Any, tau: Any, tau0: Any, limits: Any, out: Any) -> None:
    """:func:`table_peaks` of joint rates, jerks, torques and torques at rest already sampled,
    ``(n, m, 3)`` each (a moving start's round)."""
    peaks = np.zeros(7)
    for i in range(qd.shape[0]):
        for g in range(qd.shape[1]):
            for jt in range(3):
                _add(
                    peaks, limits, jt, qd[i, g, jt], qdd[i, g, jt], qddd[i, g, jt],
                    tau[i, g, jt], tau0[i, g, jt],
                )  # fmt: skip
    out[:5] = peaks[:5]
    out[5] = peaks[5] if peaks[6] else math.nan


def warm_up() -> None:
    """Load :func:`table_peaks`, :func:`table_round` and :func:`rate_peaks` (from numba's on-disk
    cache, or compiled into it the first time) so that no request pays for them: the back-end's
    warm-up runs this."""
    one, rates = np.zeros(1), np.zeros((1, 1, 3))
    table_peaks(np.zeros((2, 6, 1, 3)), one, one, one, one.copy(), np.ones((6, 3)), np.empty(6))
    phases, x = np.zeros((1, 2)), np.ones(1)
    t = round_times(phases, 1.0, 4, 1e-9)
    table_round(
        t, phases, phases, phases, phases.copy(), phases.copy(), x, x.copy(), 0,
        1e-9, np.zeros((2, 6, 1, 3)), np.ones((6, 3)), np.empty(6),
    )  # fmt: skip
    rate_peaks(rates, rates, rates, rates, rates, np.ones((6, 3)), np.empty(6))
