"""The quintic's duration bounds compiled with numba (:mod:`planners.backends.quintic_bounds`
calls it): every bound of every joint at every sample in one loop, each joint's peak refined
by the parabola through its neighbours, and the largest per limit with where it is.

The same formulas, in the same order, as the numpy form; finite inputs and positive limits only
(the caller checks). numba is imported by the compiled modules only; functions are cached on
disk.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@_jit
def _first_root(a: float, b: float, c: float) -> float:
    """:func:`planners.backends.quintic_bounds._first_root` of one sample."""
    disc = b * b - 4.0 * a * c
    den = b + math.sqrt(max(disc, 0.0))
    if disc >= 0 and den > 0:
        return -2.0 * c / den
    return np.inf


@_jit
def _series(q: int, g: int, j: int, d1: Any, d2: Any, d3: Any, t0: Any, t2: Any, s: Any,
            lim: Any, val: Any) -> None:  # fmt: skip
    """The T bound of limit class ``q`` (0 velocity … 4 torque-speed) of leg ``g``'s joint
    ``j`` at every sample, into ``val (k,)``."""
    k = val.shape[0]
    if q == 0:
        for i in range(k):
            val[i] = abs(d1[i, g, j] * s[0, i]) / lim[0, j]
    elif q == 1:
        for i in range(k):
            s1 = s[0, i]
            val[i] = math.sqrt(abs(d2[i, g, j] * (s1 * s1) + d1[i, g, j] * s[1, i]) / lim[1, j])
    elif q == 2:
        for i in range(k):
            s1, s2 = s[0, i], s[1, i]
            Jk = d3[i, g, j] * s1**3 + 3.0 * d2[i, g, j] * s1 * s2 + d1[i, g, j] * s[2, i]
            val[i] = np.cbrt(abs(Jk) / lim[2, j])
    else:
        cap = lim[3, j] if q == 3 else lim[4, j]
        per_speed = 0.0 if q == 3 else lim[4, j]
        for i in range(k):
            c = per_speed * abs(d1[i, g, j] * s[0, i]) / lim[5, j] if q == 4 else 0.0
            a0, a2 = t0[i, g, j], t2[i, g, j]
            w = min(_first_root(a2, c, a0 - cap), _first_root(-a2, c, -a0 - cap))
            val[i] = 1.0 / w if math.isfinite(w) else 0.0


@_jit
def peaks(d1: Any, d2: Any, d3: Any, t0: Any, t2: Any, s: Any, lim: Any, on: Any, T: Any,
          at: Any) -> None:  # fmt: skip
    """Per limit class ``q`` with ``on[q]``: the largest refined peak over legs and joints into
    ``T[q]`` and its (sample, leg, joint) into ``at[q]``. ``d1, d2, d3`` Q', Q'', Q''',
    ``t0, t2`` the torques at rest and their dynamic part at T = 1, all ``(k, m, 3)``;
    ``s (3, k)`` the time law's s', s'', s'''; ``lim (6, 3)`` the velocity, acceleration, jerk
    and torque limits, the stall torques and the no-load speeds."""
    k, m = d1.shape[0], d1.shape[1]
    val = np.empty(k)
    for q in range(5):
        if not on[q]:
            continue
        best, where = -np.inf, (0, 0, 0)
        first = True
        for g in range(m):
            for j in range(3):
                _series(q, g, j, d1, d2, d3, t0, t2, s, lim, val)
                kk = 0
                for i in range(k):
                    if val[i] > val[kk]:
                        kk = i
                f0 = val[kk]
                fm, fp = val[max(kk - 1, 0)], val[min(kk + 1, k - 1)]
                curv = 2.0 * f0 - fm - fp
                peak = f0
                if kk > 0 and kk < k - 1 and curv > 0:
                    peak = f0 + (fp - fm) ** 2 / (8.0 * curv)
                    if not math.isfinite(peak):
                        peak = f0
                if first or peak > best:
                    best, where, first = peak, (kk, g, j), False
        T[q] = best
        at[q, 0], at[q, 1], at[q, 2] = where
