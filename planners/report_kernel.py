"""The report's scan of a check's ratios compiled with numba
(:meth:`planners.report.ReportBuilder.from_ratio` calls it, and the verifier's rate and joint
position checks, which make their ratios as the scan reads them): in one pass, the worst
element and the samples that fail, as :func:`planners.report.scan_ratios` (the numpy form)
finds them; tests require the same answers from both.

numba is imported by the compiled modules only; the functions are cached on disk.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)  # x / 0 is inf, not an error


RATIOS, RATE, TORQUE_SPEED, RANGE = 0, 1, 2, 3  # what :func:`scan` reads as each ratio


@_jit
def _row(kind: int, value: Any, other: Any, p: Any, q: Any, k: int, row: Any) -> None:
    """Sample ``k``'s ratios into ``row (c,)``, with ``p, q (c,)`` per column: ``value`` itself
    (RATIOS); ``|value| / p`` (RATE); ``|other| / capacity``, capacity = p (1 − |value| / q), inf
    where none is left (TORQUE_SPEED, ``value`` the rates, ``other`` the torques);
    ``|value − p| / q`` (RANGE: the distance from the range's centre over its half width). One
    loop per kind: the kind is decided once per sample, not per element."""
    c = row.shape[0]
    if kind == RATIOS:
        for j in range(c):
            row[j] = value[k, j]
    elif kind == RATE:
        for j in range(c):
            row[j] = abs(value[k, j]) / p[j]
    elif kind == TORQUE_SPEED:
        for j in range(c):
            capacity = p[j] * (1.0 - abs(value[k, j]) / q[j])
            row[j] = abs(other[k, j]) / capacity if capacity > 0 else np.inf
    else:
        for j in range(c):
            row[j] = abs(value[k, j] - p[j]) / q[j]


@_jit
def scan(kind: int, value: Any, other: Any, p: Any, q: Any) -> tuple[int, float, int, int]:
    """The ratios of ``value (n, c)`` (a sample per row; made as :func:`_row`'s ``kind``; > 1
    or NaN fails), made as they are read → the flat index of the worst element and its ratio
    (the first maximum; where a ratio is NaN or +inf, the first such element, as +inf), the
    number of failing samples and the first of them (−1: none)."""
    n, c = value.shape
    best, at_best, at_bad = -np.inf, 0, -1
    n_failed, first = 0, -1
    row = np.empty(c)
    for k in range(n):
        fails = False
        _row(kind, value, other, p, q, k, row)
        for j in range(c):
            x = row[j]
            if not x <= 1.0:
                fails = True
            if at_bad < 0:
                if x != x or x == np.inf:
                    at_bad = k * c + j
                elif x > best:
                    best, at_best = x, k * c + j
        if fails:
            n_failed += 1
            if first < 0:
                first = k
    if at_bad >= 0:
        return at_bad, np.inf, n_failed, first
    return at_best, best, n_failed, first


@_jit
def scan_ratios(flat: Any) -> tuple[int, float, int, int]:
    """:func:`scan` of ratios ``flat (n, c)`` given as they are."""
    none = np.empty(0)
    return scan(RATIOS, flat, flat, none, none)
