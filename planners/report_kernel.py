"""The report's scan of a check's ratios compiled with numba
(:meth:`planners.report.ReportBuilder.from_ratio` calls it): in one pass, the worst element and
the samples that fail, as :func:`planners.report.scan_ratios` (the numpy form) finds them; tests
require the same answers from both.

numba is imported by the compiled modules only; the function is cached on disk.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def scan_ratios(flat: Any) -> tuple[int, float, int, int]:
    """Ratios ``flat (n, c)`` (a sample per row; > 1 or NaN fails) → the flat index of the worst
    element and its ratio (the first maximum; where a ratio is NaN or +inf, the first such
    element, as +inf), the number of failing samples and the first of them (−1: none)."""
    n, c = flat.shape
    best, at_best, at_bad = -np.inf, 0, -1
    n_failed, first = 0, -1
    for k in range(n):
        fails = False
        for j in range(c):
            x = flat[k, j]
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
