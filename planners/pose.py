"""Body pose ↔ support-leg mapping (docs/mathematics.md).

A body pose is (p, R): ``p (..., 3)`` the body origin in the world frame O, ``R (..., 3, 3)`` the
rotation ``O_R_C``. Feet of support legs are fixed in O: ``feet_world (n, 3)``; ``hip_body (n, 3)``
are the matching hip mounts and ``eta (n,)`` their side signs. Outputs are shaped
``(..., n, 3)`` (one row per support leg).
"""

from __future__ import annotations

import numpy as np

from .errors import FieldError
from .kinematics import LegTrig, bias_components, leg_solve, leg_trig
from .stack3 import cross3, solve3


def feet_hip_from_pose(
    p: np.ndarray, R: np.ndarray, feet_world: np.ndarray, hip_body: np.ndarray
) -> np.ndarray:
    """``Gi_P_i = Rᵀ (O_P_i − p) − C_P_Gi`` → ``(..., n, 3)`` metres, hip frames."""
    rel = feet_world - p[..., None, :]  # (..., n, 3) world frame
    return rotate_transpose(R, rel) - hip_body


def rotate(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` for ``R (..., 3, 3)`` and ``v (..., n, 3)`` → ``(..., n, 3)`` (see below)."""
    return rotate_transpose(np.swapaxes(R, -1, -2), v)


def rotate_transpose(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Rᵀ v`` for ``R (..., 3, 3)`` and ``v (..., n, 3)`` → ``(..., n, 3)``.

    Written out per component: einsum over 3 × 3 axes is several times slower on large stacks.
    """
    out = np.empty(np.broadcast_shapes(v.shape, R.shape[:-2] + (1, 3)))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    for i in range(3):
        out[..., i] = R[..., 0, i, None] * x + R[..., 1, i, None] * y + R[..., 2, i, None] * z
    return out


def foot_rate_body(
    R: np.ndarray,
    omega_world: np.ndarray,
    v_world: np.ndarray,
    p: np.ndarray,
    feet_world: np.ndarray,
) -> np.ndarray:
    """Rate of each planted foot seen in the body frame: ``ċ = −Rᵀ(ṗ + ω × (O_P − p))``.

    Shapes: ``R (..., 3, 3)``, ``omega_world, v_world, p (..., 3)`` → ``(..., n, 3)`` m/s.
    """
    rel = feet_world - p[..., None, :]
    vel_world = v_world[..., None, :] + cross3(omega_world[..., None, :], rel)
    return -rotate_transpose(R, vel_world)


def joint_rates(
    J: np.ndarray,
    R: np.ndarray,
    omega_world: np.ndarray,
    v_world: np.ndarray,
    p: np.ndarray,
    feet_world: np.ndarray,
) -> np.ndarray:
    """Joint velocities that keep the feet planted (the paper's mapping plus translation).

    ``q̇_i = −J_i⁻¹ Rᵀ (ṗ + ω × (O_P_i − p))``, solved (never inverted).
    ``J (..., n, 3, 3)`` → ``(..., n, 3)`` rad/s.
    """
    return solve3(J, foot_rate_body(R, omega_world, v_world, p, feet_world))


def joint_rates_and_accelerations(
    R: np.ndarray,
    omega_world: np.ndarray,
    omega_dot_world: np.ndarray,
    v_world: np.ndarray,
    a_world: np.ndarray,
    p: np.ndarray,
    feet_world: np.ndarray,
    lengths: np.ndarray,
    eta: np.ndarray,
    *,
    q: np.ndarray | None = None,
    qd: np.ndarray | None = None,
    trig: LegTrig | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """q̇ and q̈ ``(n, m, 3)`` that keep the feet planted, analytic.

    With ``c = Rᵀ(O_P − p)`` the foot in the body frame, ``ω_b = Rᵀω`` and ``v_b = Rᵀṗ``:
    ``ċ = −(v_b + ω_b × c)``, ``c̈ = −(Rᵀp̈ − ω_b × v_b + Rᵀω̇ × c + ω_b × ċ)``, and
    ``J q̇ = ċ``, ``J q̈ = c̈ − J̇ q̇`` (hip frames are parallel to the body's), each solved by the
    leg's structure (:func:`~planners.kinematics.leg_solve`). Give ``q`` or its ``trig`` (from
    :func:`ik`) at which J is taken; a given ``qd`` is used in J̇q̇ instead of the one computed
    here. Body motion ``(n, 3)``, ``R (n, 3, 3)``, ``feet_world (m, 3)``, ``eta (m,)``. Written
    component by component on ``(n, m)`` arrays: the work is a few hundred flops per leg and
    sample, and strided ``[..., k]`` views of stacked vectors would cost more than the flops.
    """
    if trig is None:
        if q is None:
            raise TypeError("give q or trig")
        trig = leg_trig(q, lengths)
    Rc = [[R[..., i, k][..., None] for k in range(3)] for i in range(3)]  # (n, 1) each

    def to_body(v: np.ndarray) -> list[np.ndarray]:  # Rᵀ v for v (n, 3): components (n, 1)
        v0, v1, v2 = (v[..., i][..., None] for i in range(3))
        return [Rc[0][k] * v0 + Rc[1][k] * v1 + Rc[2][k] * v2 for k in range(3)]

    rel = feet_world - p[..., None, :]  # (n, m, 3) world frame
    r0, r1, r2 = rel[..., 0], rel[..., 1], rel[..., 2]
    c = [Rc[0][k] * r0 + Rc[1][k] * r1 + Rc[2][k] * r2 for k in range(3)]  # (n, m) body frame
    w, vb = to_body(omega_world), to_body(v_world)
    wd, ab = to_body(omega_dot_world), to_body(a_world)
    cd = [-(vb[k] + _cross(w, c, k)) for k in range(3)]
    qd_out = leg_solve(trig, lengths, eta, *cd)
    lin = [ab[k] - _cross(w, vb, k) for k in range(3)]  # (n, 1)
    cdd = [-(lin[k] + _cross(wd, c, k) + _cross(w, cd, k)) for k in range(3)]
    rates = qd_out if qd is None else (qd[..., 0], qd[..., 1], qd[..., 2])
    bias = bias_components(*rates, trig, lengths, eta)
    qdd_out = leg_solve(trig, lengths, eta, *(cdd[k] - bias[k] for k in range(3)))
    return np.stack(qd_out, axis=-1), np.stack(qdd_out, axis=-1)


def _cross(a: list[np.ndarray], b: list[np.ndarray], k: int) -> np.ndarray:
    """Component ``k`` of a × b for vectors given as lists of their three components."""
    i, j = (k + 1) % 3, (k + 2) % 3
    return a[i] * b[j] - a[j] * b[i]


def estimate_pose(
    feet_world: np.ndarray, feet_body: np.ndarray, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Body pose from measured feet: weighted Kabsch / orthogonal Procrustes with translation.

    Minimises ``Σ w_i |R b_i + p − w_i|²`` over rotations (det +1) and translations.
    ``feet_world, feet_body (N, 3)``, N ≥ 3 and not collinear. Returns ``(p (3,), R (3, 3), rms)``
    where ``rms`` is the root-mean-square residual in metres.
    """
    W = np.asarray(feet_world, dtype=float)
    B = np.asarray(feet_body, dtype=float)
    if W.shape != B.shape or W.ndim != 2 or W.shape[1] != 3:
        raise FieldError(
            ("feet_world",),
            f"feet_world and feet_body must both be (N, 3); got {W.shape} and {B.shape}",
        )
    if W.shape[0] < 3:
        raise FieldError(("feet_world",), f"estimate_pose needs at least 3 feet, got {W.shape[0]}")
    w = np.ones(len(W)) if weights is None else np.asarray(weights, dtype=float)
    w = w / w.sum()
    cw, cb = w @ W, w @ B
    H = ((B - cb) * w[:, None]).T @ (W - cw)  # Σ w b̃ w̃ᵀ
    U, S, Vt = np.linalg.svd(H)
    if S[1] < 1e-12 * max(S[0], 1e-300):
        raise FieldError(("feet_world",), "the feet are collinear; the rotation is not determined")
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    p = cw - R @ cb
    resid = B @ R.T + p - W
    rms = float(np.sqrt(np.mean(np.sum(resid**2, axis=1))))
    return p, R, rms


def tripod_rotation_paper(feet_world: np.ndarray, feet_body: np.ndarray) -> np.ndarray:
    """The paper's tripod formula ``R = [P_a P_b P_c][C_P_a C_P_b C_P_c]⁻¹`` (p = 0 only).

    ``feet_world, feet_body (3, 3)`` with one foot per row. Valid only for exact data with the body
    origin at the world origin; for noisy data it returns a matrix that is not a rotation. Kept as a
    reference for tests; use :func:`estimate_pose`.
    """
    # R Bᵀ = Wᵀ  ⇔  B Rᵀ = W
    return np.linalg.solve(np.asarray(feet_body, float), np.asarray(feet_world, float)).T
