"""A scaling round's peaks read off the straight path's table, compiled with numba
(:func:`planners.backends.ruckig.shares.table_ratios` calls it): the same interpolation and
formulas as :meth:`planners.backends.ruckig.table.PathTable.rates_at` and the same ratios as
:func:`planners.backends.ruckig.shares.joint_ratios`, in one pass over samples and joints
instead of a dozen array passes. Tests require the same shares from both forms.

numba is imported by the compiled modules only; the function is cached on disk.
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
    peaks = np.zeros(5)
    share, seen = -np.inf, False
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
                peaks[0] = _peak(peaks[0], abs(qd) / limits[0, jt])
                peaks[1] = _peak(peaks[1], abs(qdd) / limits[1, jt])
                peaks[2] = _peak(peaks[2], abs(qddd) / limits[2, jt])
                peaks[3] = _peak(peaks[3], abs(tau) / limits[3, jt])
                capacity = limits[4, jt] * (1.0 - abs(qd) / limits[5, jt])
                peaks[4] = _peak(peaks[4], abs(tau) / capacity if capacity > 0 else np.inf)
                rest = abs(r[3])
                room = limits[3, jt] - rest
                if room > 0:
                    used = abs(tau) - rest
                    x = (used if used > 0.0 or used != used else 0.0) / room
                else:
                    x = np.inf
                if x == x:
                    share, seen = max(share, x), True
    out[:5] = peaks
    out[5] = share if seen else math.nan
    return finite


def warm_up() -> None:
    """Load :func:`table_peaks` (from numba's on-disk cache, or compiled into it the first time)
    so that no request pays for it: the back-end's warm-up runs this."""
    one = np.zeros(1)
    table_peaks(np.zeros((2, 6, 1, 3)), one, one, one, one.copy(), np.ones((6, 3)), np.empty(6))
