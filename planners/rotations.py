"""Posture conventions (docs/conventions.md): E = (ψ, θ, φ), ``O_R_C = Rz(ψ) Ry(θ) Rx(φ)``.

Y is forward in hexapose, so the paper's "pitch" θ (about Y) tilts the body sideways and its "roll"
φ (about X) tilts it nose up/down; the names are kept as in the paper.
All functions broadcast over leading axes: ``E (..., 3)``, ``R (..., 3, 3)``.
"""

from __future__ import annotations

import numpy as np

from . import engines


def euler_to_matrix(E: np.ndarray, *, engine: str = "compiled") -> np.ndarray:
    """``E (..., 3)`` = (ψ, θ, φ) → ``O_R_C (..., 3, 3)``. ``engine="compiled"`` (the default):
    a batch ``(n, 3)`` in one compiled pass (:mod:`planners.rotations_kernel`, to rounding);
    ``"numpy"`` (and every other shape): numpy."""
    E = np.asarray(E, dtype=float)
    if engines.compiled(engine) and E.ndim == 2 and E.shape[1] == 3:
        from .rotations_kernel import euler_matrices

        R = np.empty((len(E), 3, 3))
        euler_matrices(engines.kernel_arrays(E)[0], R)
        return R
    return _zyx(E[..., 0], E[..., 1], E[..., 2])


def euler_grid_to_matrix(yaw: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Rotations of the grid ``yaw × pitch × roll`` (1-D axes) → ``(nψ, nθ, nφ, 3, 3)``.

    Trigonometry is evaluated once per axis value and broadcast.
    """
    return _zyx(
        np.asarray(yaw, float)[:, None, None],
        np.asarray(pitch, float)[None, :, None],
        np.asarray(roll, float)[None, None, :],
    )


def _zyx(psi: np.ndarray, theta: np.ndarray, phi: np.ndarray) -> np.ndarray:
    return _zyx_trig(
        np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    )


def _zyx_trig(
    cps: np.ndarray,
    sps: np.ndarray,
    cth: np.ndarray,
    sth: np.ndarray,
    cph: np.ndarray,
    sph: np.ndarray,
) -> np.ndarray:
    R = np.empty(np.broadcast_shapes(cps.shape, cth.shape, cph.shape) + (3, 3))
    R[..., 0, 0] = cps * cth
    R[..., 0, 1] = -sps * cph + cps * sth * sph
    R[..., 0, 2] = sps * sph + cps * sth * cph
    R[..., 1, 0] = sps * cth
    R[..., 1, 1] = cps * cph + sps * sth * sph
    R[..., 1, 2] = -cps * sph + sps * sth * cph
    R[..., 2, 0] = -sth
    R[..., 2, 1] = cth * sph
    R[..., 2, 2] = cth * cph
    return R


def matrix_to_euler(R: np.ndarray) -> np.ndarray:
    """``O_R_C (..., 3, 3)`` → ``E (..., 3)`` with θ ∈ [−π/2, π/2] (ψ, φ ∈ (−π, π])."""
    R = np.asarray(R, dtype=float)
    E = np.empty(R.shape[:-2] + (3,))
    E[..., 0] = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    E[..., 1] = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    E[..., 2] = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    return E


def euler_rate_matrix(E: np.ndarray) -> np.ndarray:
    """W(ψ, θ) with ω_world = W Ė (singular at cos θ = 0). ``(..., 3)`` → ``(..., 3, 3)``."""
    E = np.asarray(E, dtype=float)
    cps, sps = np.cos(E[..., 0]), np.sin(E[..., 0])
    cth, sth = np.cos(E[..., 1]), np.sin(E[..., 1])
    W = np.zeros(E.shape[:-1] + (3, 3))
    W[..., 0, 1] = -sps
    W[..., 0, 2] = cps * cth
    W[..., 1, 1] = cps
    W[..., 1, 2] = sps * cth
    W[..., 2, 0] = 1.0
    W[..., 2, 2] = -sth
    return W


def _trig(E: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """cos ψ, sin ψ, cos θ, sin θ of ``E (..., 3)``: all W(ψ, θ) and Ẇ need."""
    return np.cos(E[..., 0]), np.sin(E[..., 0]), np.cos(E[..., 1]), np.sin(E[..., 1])


def _w_times(trig: tuple[np.ndarray, ...], v: np.ndarray) -> np.ndarray:
    """W(ψ, θ) v for ``v (..., 3)``; W's columns (0, 0, 1), (−sψ, cψ, 0), (cψ cθ, sψ cθ, −sθ)."""
    cps, sps, cth, sth = trig
    out = np.empty(np.broadcast_shapes(cps.shape, v.shape[:-1]) + (3,))
    out[..., 0] = -sps * v[..., 1] + cps * cth * v[..., 2]
    out[..., 1] = cps * v[..., 1] + sps * cth * v[..., 2]
    out[..., 2] = v[..., 0] - sth * v[..., 2]
    return out


def _wdot_times(trig: tuple[np.ndarray, ...], Ed: np.ndarray) -> np.ndarray:
    """Ẇ Ė, the velocity-product part of ω̇."""
    cps, sps, cth, sth = trig
    dps, dth, dph = Ed[..., 0], Ed[..., 1], Ed[..., 2]
    out = np.empty(np.broadcast_shapes(cps.shape, Ed.shape[:-1]) + (3,))
    out[..., 0] = -cps * dps * dth + (-sps * dps * cth - cps * sth * dth) * dph
    out[..., 1] = -sps * dps * dth + (cps * dps * cth - sps * sth * dth) * dph
    out[..., 2] = -cth * dth * dph
    return out


def euler_rates_to_omega(E: np.ndarray, Ed: np.ndarray) -> np.ndarray:
    """World angular velocity ω = W(E) Ė. ``(..., 3), (..., 3)`` → ``(..., 3)`` rad/s."""
    E, Ed = np.asarray(E, dtype=float), np.asarray(Ed, dtype=float)
    return _w_times(_trig(E), Ed)


def euler_accels_to_omega_dot(E: np.ndarray, Ed: np.ndarray, Edd: np.ndarray) -> np.ndarray:
    """World angular acceleration ω̇ = W Ë + Ẇ Ė. All ``(..., 3)`` → ``(..., 3)`` rad/s²."""
    E, Ed, Edd = (np.asarray(a, dtype=float) for a in (E, Ed, Edd))
    trig = _trig(E)
    return _w_times(trig, Edd) + _wdot_times(trig, Ed)


def euler_motion(
    E: np.ndarray, Ed: np.ndarray, Edd: np.ndarray, *, engine: str = "compiled"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(R, ω, ω̇)``: :func:`euler_to_matrix`, :func:`euler_rates_to_omega` and
    :func:`euler_accels_to_omega_dot` of ``E, Ė, Ë (..., 3)`` at once, each angle's cosine and
    sine evaluated once. ``engine="numpy"``: the same operations in the same order, so the same
    numbers to the bit; ``"compiled"`` (the default): for a batch ``(n, 3)`` of each, one
    compiled pass (:mod:`planners.rotations_kernel`, the same formulas, to rounding), which
    spares a call its two dozen array operations."""
    E, Ed, Edd = (np.asarray(a, dtype=float) for a in (E, Ed, Edd))
    if (
        engines.compiled(engine)
        and E.ndim == 2
        and E.shape[1] == 3
        and E.shape == Ed.shape == Edd.shape
    ):
        from .rotations_kernel import euler_kinematics

        n = len(E)
        R, omega, omega_dot = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
        e, ed, edd = engines.kernel_arrays(E, Ed, Edd)
        euler_kinematics(e, ed, edd, R, omega, omega_dot)
        return R, omega, omega_dot
    trig = _trig(E)
    cps, sps, cth, sth = trig
    R = _zyx_trig(cps, sps, cth, sth, np.cos(E[..., 2]), np.sin(E[..., 2]))
    return R, _w_times(trig, Ed), _w_times(trig, Edd) + _wdot_times(trig, Ed)


def skew(v: np.ndarray) -> np.ndarray:
    """[v]× for ``v (..., 3)`` → ``(..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape + (3,))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def geodesic_angle(R0: np.ndarray, R1: np.ndarray) -> np.ndarray:
    """Angle of the relative rotation R0ᵀ R1, rad. ``(..., 3, 3)`` pairs → ``(...)``."""
    c = (np.einsum("...ji,...ji->...", R0, R1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))
