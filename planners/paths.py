"""Posture paths and time laws.

A posture path maps a path parameter s ∈ [0, 1] to a body pose: the translation is linear in s;
the orientation is linear in Euler angles (the paper) or follows the SO(3) geodesic (no Euler
singularity). A time law gives s(t) and its derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from .errors import FieldError
from .rotations import (
    euler_motion,
    euler_to_matrix,
    matrix_to_euler,
)

PathKind = Literal["euler", "geodesic"]


@lru_cache(maxsize=16)
def unit_grid(n: int) -> np.ndarray:
    """``n`` evenly spaced path parameters on [0, 1], read-only: the fixed grids of the checks
    and tables are made once."""
    s = np.linspace(0.0, 1.0, n)
    s.setflags(write=False)
    return s


def quintic_s(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its first three derivatives with respect to τ."""
    t = np.asarray(tau, dtype=float)
    t2 = t * t
    s = t2 * t * (10.0 + t * (-15.0 + 6.0 * t))
    s1 = 30.0 * t2 * (1.0 - t) ** 2
    s2 = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    s3 = 60.0 * (1.0 - 6.0 * t + 6.0 * t2)
    return s, s1, s2, s3


@dataclass(frozen=True)
class BodyMotion:
    """Body motion samples, world frame: ``(n, 3)`` arrays and ``R (n, 3, 3)``."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    R: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    euler: np.ndarray | None = None  # (n, 3) continuous Euler angles of R, when known


@dataclass(frozen=True)
class PosturePath:
    """Straight posture path from (p0, E0) to (p1, E1). Vectors ``(3,)``; Euler E = (ψ, θ, φ)."""

    p0: np.ndarray
    E0: np.ndarray
    p1: np.ndarray
    E1: np.ndarray
    kind: PathKind = "euler"

    def motion(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray) -> BodyMotion:
        """Body motion for path parameter ``s (n,)`` and its time derivatives ṡ, s̈ ``(n,)``."""
        s, sd, sdd = (np.asarray(a, dtype=float)[:, None] for a in (s, sd, sdd))
        dp = self.p1 - self.p0
        position, velocity, acceleration = self.p0 + dp * s, dp * sd, dp * sdd
        if self.kind == "euler":
            dE = self.E1 - self.E0
            E = self.E0 + dE * s
            R, omega, omega_dot = euler_motion(E, dE * sd, dE * sdd)
        elif self.kind == "geodesic":
            from scipy.spatial.transform import Rotation  # slow to import: only when used

            R0 = euler_to_matrix(self.E0)
            rho = Rotation.from_matrix(R0.T @ euler_to_matrix(self.E1)).as_rotvec()  # body frame
            R = R0 @ Rotation.from_rotvec(s * rho).as_matrix()
            axis_world = R0 @ rho  # R(s) ρ = R0 ρ: the axis is fixed in the world
            omega, omega_dot = axis_world * sd, axis_world * sdd
            E = self.continuous_euler(R, s[:, 0])
        else:
            raise FieldError(
                ("options", "path"), f"must be 'euler' or 'geodesic', got {self.kind!r}"
            )
        return BodyMotion(position, velocity, acceleration, R, omega, omega_dot, E)

    def continuous_euler(self, R: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Euler angles of ``R (n, 3, 3)`` at path parameters ``s (n,)`` without 2π jumps: ψ and
        φ are shifted by whole turns towards the Euler-linear reference E0 + s (E1 − E0), so a
        path through ψ = ±π stays continuous, and the ends are exactly E0 and E1."""
        E = matrix_to_euler(R)
        ref = self.E0 + (self.E1 - self.E0) * s[:, None]
        turn = 2.0 * np.pi
        E[:, [0, 2]] += turn * np.round((ref[:, [0, 2]] - E[:, [0, 2]]) / turn)
        ends = (s == 0.0) | (s == 1.0)
        if ends.any():
            near = np.abs(E[ends] - ref[ends]).max(axis=1) < 1e-9
            E[np.flatnonzero(ends)[near]] = ref[ends][near]
        return E

    def poses(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p (n, 3), R (n, 3, 3))`` at path parameters ``s (n,)``."""
        s = np.asarray(s, dtype=float)
        position = self.p0 + (self.p1 - self.p0) * s[:, None]
        if self.kind == "euler":
            return position, euler_to_matrix(self.E0 + (self.E1 - self.E0) * s[:, None])
        return position, self.motion(s, np.zeros_like(s), np.zeros_like(s)).R
