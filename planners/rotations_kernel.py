""":func:`planners.rotations.euler_motion` and :func:`~planners.rotations.euler_to_matrix`
compiled with numba (their ``engine="compiled"``, the default, for a batch of poses): R [, ω
and ω̇] of the Euler angles [and their rates] in one pass, the same formulas in the same order
as the numpy form. Tests require the same numbers to
rounding (numpy's and the C library's sine and cosine may differ in the last bit).

numba is imported by the compiled modules only; the function is cached on disk.
"""

from __future__ import annotations

import math
from typing import Any

import numba

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _matrix(E: Any, i: int, R: Any) -> tuple[float, float, float, float]:
    """R[i] of E[i]; returns (cos ψ, sin ψ, cos θ, sin θ), what ω and ω̇ read."""
    cps, sps = math.cos(E[i, 0]), math.sin(E[i, 0])
    cth, sth = math.cos(E[i, 1]), math.sin(E[i, 1])
    cph, sph = math.cos(E[i, 2]), math.sin(E[i, 2])
    R[i, 0, 0] = cps * cth
    R[i, 0, 1] = -sps * cph + cps * sth * sph
    R[i, 0, 2] = sps * sph + cps * sth * cph
    R[i, 1, 0] = sps * cth
    R[i, 1, 1] = cps * cph + sps * sth * sph
    R[i, 1, 2] = -cps * sph + sps * sth * cph
    R[i, 2, 0] = -sth
    R[i, 2, 1] = cth * sph
    R[i, 2, 2] = cth * cph
    return cps, sps, cth, sth


@_jit
def euler_matrices(E: Any, R: Any) -> None:
    """For ``E (n, 3)`` (rad) fills ``R (n, 3, 3)`` = O_R_C."""
    for i in range(E.shape[0]):
        _matrix(E, i, R)


@_jit
def euler_kinematics(E: Any, Ed: Any, Edd: Any, R: Any, omega: Any, omega_dot: Any) -> None:
    """For ``E, Ed, Edd (n, 3)`` (rad, rad/s, rad/s²) fills ``R (n, 3, 3)`` = O_R_C,
    ``omega (n, 3)`` = W Ė and ``omega_dot (n, 3)`` = W Ë + Ẇ Ė (world frame)."""
    for i in range(E.shape[0]):
        cps, sps, cth, sth = _matrix(E, i, R)
        omega[i, 0] = -sps * Ed[i, 1] + cps * cth * Ed[i, 2]
        omega[i, 1] = cps * Ed[i, 1] + sps * cth * Ed[i, 2]
        omega[i, 2] = Ed[i, 0] - sth * Ed[i, 2]
        dps, dth, dph = Ed[i, 0], Ed[i, 1], Ed[i, 2]
        wd0 = -cps * dps * dth + (-sps * dps * cth - cps * sth * dth) * dph
        wd1 = -sps * dps * dth + (cps * dps * cth - sps * sth * dth) * dph
        wd2 = -cth * dth * dph
        omega_dot[i, 0] = (-sps * Edd[i, 1] + cps * cth * Edd[i, 2]) + wd0
        omega_dot[i, 1] = (cps * Edd[i, 1] + sps * cth * Edd[i, 2]) + wd1
        omega_dot[i, 2] = (Edd[i, 0] - sth * Edd[i, 2]) + wd2
