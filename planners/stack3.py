"""Stacks of 3-vectors and 3 × 3 systems over the last axes, written out per component: on the
small stacks of the planners (legs × samples) a reduction or a LAPACK call per 3 × 3 costs more
than the arithmetic."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis, broadcasting (written out: faster than np.cross on stacks)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def dot3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a · b over the last axis of length 3 (written out: a reduction over 3 is slow)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


@dataclass(frozen=True)
class Factor3:
    """A stack of 3 × 3 matrices prepared for repeated solves by Cramer's rule: rows of the
    adjugate (cross products of J's columns) and 1 / det J."""

    r0: np.ndarray
    r1: np.ndarray
    r2: np.ndarray
    inv_det: np.ndarray

    @classmethod
    def of(cls, J: np.ndarray) -> Factor3:
        c0, c1, c2 = J[..., :, 0], J[..., :, 1], J[..., :, 2]
        r0 = cross3(c1, c2)
        with np.errstate(divide="ignore"):  # exactly singular: inf, flagged downstream
            inv_det = 1.0 / dot3(c0, r0)
        return cls(r0, cross3(c2, c0), cross3(c0, c1), inv_det)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with ``J x = b``; inf/NaN where J is exactly singular (the verifier counts NaN as a
        failure and its singularity check names the leg)."""
        x = np.empty(np.broadcast_shapes(self.r0.shape, b.shape))
        with np.errstate(invalid="ignore", over="ignore"):
            x[..., 0] = dot3(self.r0, b) * self.inv_det
            x[..., 1] = dot3(self.r1, b) * self.inv_det
            x[..., 2] = dot3(self.r2, b) * self.inv_det
        return x


def solve3(J: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``J x = b`` for stacks of 3 × 3 systems, ``J (..., 3, 3)``, ``b (..., 3)``.

    Cramer's rule with column cross products: x_k = b · (c_{k+1} × c_{k+2}) / det J. Exact for
    regular J and much faster than LAPACK per tiny matrix; callers keep away from singular J
    (the verifier's singularity floor), where any solve is ill-conditioned.
    """
    return Factor3.of(J).solve(b)
