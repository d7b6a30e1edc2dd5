"""The straight posture path as toppra sees it: the exact joint path (:class:`JointPath`, a
geometric path of toppra's), its torque constraint, the limits' velocity bounds, and the
gridpoint profile toppra returns (:class:`Profile`), evaluated in closed form."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from ...limits import Limits
from ...paths import PosturePath
from ...planning import PlanningProblem
from ...robot import JOINT_NAMES
from ..kit import INF, path_derivatives

X_REF_FLOOR = 1e-8  # (1/s²) the smallest ṡ² the torque-speed line is linearised at, in s
X_REF_CEILING = 1e6  # … and the largest


def load_toppra() -> Any:
    import toppra  # heavy (imports matplotlib): only here, loaded at worker warm-up
    import toppra.algorithm
    import toppra.constraint

    return toppra


class _Evaluations:
    """The last path evaluation, ``(q, q', q'', τ0, τ_s̈, τ_ṡ²)`` at one σ array: toppra asks for
    orders 0, 1 and 2 at the same gridpoints. Shared by a path and its scaled views."""

    def __init__(self) -> None:
        self.key: np.ndarray | None = None
        self.val: tuple[np.ndarray, ...] = ()


class JointPath:
    """The exact joint path of the support legs, s ∈ [0, scale] → ``(dof,)`` (dof = 3 m) with
    σ = s / scale, as a toppra geometric path (:func:`joint_path` makes it a subclass of
    toppra's ``AbstractGeometricPath``); scale 1 is σ itself. toppra is given a view scaled so
    that the ṡ² it works with is about 1 (:func:`path_scale`): for a tiny motion in σ, ṡ² would
    be ~1e13 and its LPs fail. Derivatives and torque terms are by s."""

    def __init__(
        self,
        problem: PlanningProblem,
        path: PosturePath,
        scale: float = 1.0,
        evaluations: _Evaluations | None = None,
    ) -> None:
        self.problem, self.path, self.scale = problem, path, scale
        self.m = problem.stance.n
        self._cache = evaluations if evaluations is not None else _Evaluations()
        self.tau: np.ndarray | None = None

    def scaled(self, scale: float) -> JointPath:
        """The same path over s ∈ [0, scale] (a power of two: s / scale is then exactly the σ
        of the unscaled path, so the two share their evaluations)."""
        return type(self)(self.problem, self.path, scale, self._cache)

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', q'', τ0) at ``s (k,)``, each ``(k, dof)`` (τ0: torques at rest)."""
        q, d1, d2, tau, _, _ = self._evaluate(s)
        return q, d1, d2, tau

    def torque_terms(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """τ0, τ_s̈, τ_ṡ² ``(k, dof)``: τ = τ0 + τ_s̈ s̈ + τ_ṡ² ṡ²."""
        _, _, _, tau0, tau_a, tau_b = self._evaluate(s)
        return tau0, tau_a, tau_b

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        sigma, c = s / self.scale, self._cache
        if c.key is None or c.key.shape != sigma.shape or not np.array_equal(c.key, sigma):
            pd = path_derivatives(self.problem, self.path, sigma)
            if pd.q is None or pd.tau_sdd is None or pd.tau_sd2 is None:
                raise RuntimeError("path_derivatives gave no joint path or torque terms")
            k = len(sigma)
            c.key = sigma.copy()
            c.val = tuple(
                a.reshape(k, -1) for a in (pd.q, pd.d1, pd.d2, pd.tau, pd.tau_sdd, pd.tau_sd2)
            )
        if self.scale == 1.0:
            return c.val
        q, d1, d2, tau, tau_a, tau_b = c.val
        k1, k2 = 1.0 / self.scale, 1.0 / self.scale**2  # d/ds = (1 / scale) d/dσ
        return q, d1 * k1, d2 * k2, tau, tau_a * k1, tau_b * k2

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        s = np.asarray(path_positions, dtype=float)
        out = self.evaluate(np.atleast_1d(s))[order]
        return out[0] if s.ndim == 0 else out

    @property
    def dof(self) -> int:
        return 3 * self.m

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.scale])


def path_scale(d1: np.ndarray, accel: np.ndarray) -> float:
    """The power of two nearest √(D / a) for D the largest |dq/dσ| ``d1 (k, dof)`` and a the
    largest acceleration limit ``accel (3,)`` (1 where either is not a positive number): in
    s = σ × this, the ṡ² that the acceleration limits allow over the path is about 1, whatever
    the motion's size (a 1e-6 rad motion has ṡ² ~ 1e13 in σ)."""
    peak = float(np.max(np.abs(d1))) if d1.size else 0.0
    a = float(np.max(accel)) if np.size(accel) else 0.0
    if not (peak > 0.0 and math.isfinite(peak) and a > 0.0 and math.isfinite(a)):
        return 1.0
    return float(2.0 ** round(0.5 * math.log2(peak / a)))


@cache
def torque_constraint_class() -> type:
    """toppra's canonical linear constraint for |τ0 + τ_s̈ u + τ_ṡ² x| ≤ τ_max (u = s̈, x = ṡ²)."""
    base = load_toppra().constraint.linear_constraint.LinearConstraint

    class TorqueConstraint(base):  # type: ignore[misc, valid-type]
        """Rows ±τ ≤ τ_max and ±τ + κ (x + x_r) / (2 √x_r) ≤ τ_stall (module docstring);
        ``kappa`` and ``x_ref`` per gridpoint, None without a torque-speed line."""

        def __init__(
            self,
            jp: JointPath,
            cap: np.ndarray,
            stall: np.ndarray | None,
            kappa: np.ndarray | None,
            x_ref: np.ndarray | None,
        ) -> None:
            super().__init__()
            self.dof = jp.dof
            self.jp, self.cap, self.stall, self.kappa, self.x_ref = jp, cap, stall, kappa, x_ref
            self.identical = True

        def compute_constraint_params(self, path: Any, gridpoints: np.ndarray) -> tuple[Any, ...]:
            tau0, tau_a, tau_b = self.jp.torque_terms(np.asarray(gridpoints, dtype=float))
            a, b, c, g = [tau_a, -tau_a], [tau_b, -tau_b], [tau0, -tau0], [self.cap, self.cap]
            if self.kappa is not None and self.x_ref is not None and self.stall is not None:
                r = np.sqrt(self.x_ref)[:, None]
                for sign in (1.0, -1.0):
                    a.append(sign * tau_a)
                    b.append(sign * tau_b + self.kappa / (2.0 * r))
                    c.append(sign * tau0 + self.kappa * r / 2.0)
                    g.append(self.stall)
            A, B, C = (np.concatenate(v, axis=1) for v in (a, b, c))
            return A, B, C, np.eye(A.shape[1]), np.concatenate(g), None, None

    return TorqueConstraint


@cache
def joint_path_class() -> type:
    return type("JointPath", (JointPath, load_toppra().interpolator.AbstractGeometricPath), {})


def joint_path(problem: PlanningProblem, path: PosturePath) -> JointPath:
    """A :class:`JointPath` that toppra accepts as its geometric path."""
    cls: type[JointPath] = joint_path_class()
    return cls(problem, path)


@dataclass(frozen=True)
class Profile:
    """TOPP-RA's gridpoint profile: ṡ at gridpoints ``s (N+1,)``, constant s̈ per segment."""

    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray  # (N+1,) time at each gridpoint
    u: np.ndarray  # (N,) path acceleration per segment

    @classmethod
    def of(cls, s: np.ndarray, sd: np.ndarray) -> Profile:
        ds = np.diff(s)
        sd = np.maximum(sd, 0.0)
        u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        with np.errstate(divide="ignore"):
            dt = 2.0 * ds / (sd[1:] + sd[:-1])
        return cls(s, sd, np.concatenate([[0.0], np.cumsum(dt)]), u)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, ṡ, s̈ at times ``t (n,)`` in closed form per segment (vectorised)."""
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1)
        tau = np.clip(t - self.t[i], 0.0, None)
        sd0, u = self.sd[i], self.u[i]
        s = np.clip(self.s[i] + sd0 * tau + 0.5 * u * tau * tau, 0.0, 1.0)
        sd = np.maximum(sd0 + u * tau, 0.0)
        return s, sd, u.copy()

    def scaled(self, k: float) -> Profile:
        """The same path in k times the time: ṡ / k, s̈ / k² (every rate limit still holds)."""
        return Profile(self.s, self.sd / k, self.t * k, self.u / k**2)

    def lasting(self, T: float) -> Profile:
        """:meth:`scaled` to last exactly ``T`` (the last gridpoint's time is T itself, not
        T_opt × (T / T_opt) rounded)."""
        out = self.scaled(T / self.duration)
        out.t[-1] = T
        return out


def velocity_bounds(
    lim: Limits, m: int, tau: np.ndarray, scale: dict[str, float], with_speed_line: bool = True
) -> np.ndarray:
    """(N+1, dof) the velocity limit at each gridpoint: min(v_max, ω0 (1 − |τ0(σ)| / τ_stall))
    (with the torque-speed line at rest), or v_max alone."""
    v = np.tile(lim.velocity, m) * scale["velocity"]
    if not with_speed_line or not np.isfinite(lim.omega_no_load).any():
        return np.broadcast_to(v, tau.shape)
    w0, stall = np.tile(lim.omega_no_load, m), np.tile(lim.tau_stall, m)
    return np.minimum(v, w0 * (1.0 - np.abs(tau) / stall) * scale["torque_speed"])


_ACCELERATION: dict[bytes, Any] = {}  # bounded below: one entry per limits and scale


def _acceleration_constraint(toppra: Any, a: np.ndarray) -> Any:
    """toppra's joint acceleration constraint for the limits ``a (dof,)``, built once per
    limits: its constructor formats every joint's limit row into a repr string (numpy's
    array2string, milliseconds for 18 joints), and the object holds nothing else of a solve
    (the path and gridpoints come with each ``compute_constraint_params``)."""
    key = a.tobytes()
    c = _ACCELERATION.get(key)
    if c is None:
        if len(_ACCELERATION) >= 64:
            _ACCELERATION.clear()
        c = _ACCELERATION[key] = toppra.constraint.JointAccelerationConstraint(
            np.stack([-a, a], axis=-1),
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation,
        )
    return c


def constraints(
    toppra: Any,
    jp: JointPath,
    lim: Limits,
    grid: np.ndarray,
    tau: np.ndarray,
    scale: dict[str, float],
    x_ref: np.ndarray | None = None,
) -> list[Any]:
    """``x_ref (N+1,)``: where the torque-speed line is linearised (ṡ², floored > 0)."""
    m = jp.m
    v_grid = velocity_bounds(lim, m, tau, scale, with_speed_line=False)
    bounds = np.stack([-v_grid, v_grid], axis=-1)  # (N+1, dof, 2)

    index = {float(s): i for i, s in enumerate(grid)}

    def vlim(s: float) -> np.ndarray:  # toppra asks at the gridpoints, one at a time
        i = index.get(float(s))
        if i is None:  # not a gridpoint (toppra asks vlim(0) to learn the dof)
            i = min(int(np.searchsorted(grid, s - 1e-12)), len(grid) - 1)
        return bounds[i]

    a = np.tile(lim.acceleration, m) * scale["acceleration"]
    out = [
        toppra.constraint.JointVelocityConstraintVarying(vlim),
        _acceleration_constraint(toppra, a),
    ]
    speed_line = np.isfinite(lim.omega_no_load).any()
    if np.isfinite(lim.torque).any() or speed_line:
        cap = np.tile(np.where(np.isfinite(lim.torque), lim.torque, INF), m) * scale["torque"]
        stall = kappa = None
        if speed_line:
            _, d1, _, _ = jp.evaluate(grid)
            stall = np.tile(lim.tau_stall, m) * scale["torque_speed"]
            kappa = np.abs(d1) * np.tile(lim.tau_stall / lim.omega_no_load, m)
        out.append(torque_constraint_class()(jp, cap, stall, kappa, x_ref))
    return out


def torque_at_rest(
    problem: PlanningProblem, grid: np.ndarray, tau: np.ndarray
) -> tuple[str, dict[str, Any]] | None:
    lim = problem.limits
    m = problem.stance.n
    cap = np.tile(np.minimum(lim.torque, lim.tau_stall), m)
    use = np.abs(tau) / cap
    if not np.any(use >= 1.0):
        return None
    k, c = (int(i) for i in np.unravel_index(int(np.argmax(use)), use.shape))
    joint = f"{problem.stance.support[c // 3]}.{JOINT_NAMES[c % 3]}"
    info = {
        "joint": joint,
        "sigma": float(grid[k]),
        "value_nm": float(tau[k, c]),
        "limit_nm": float(cap[c]),
    }
    msg = (
        f"no timing meets the limits: the quasi-static torque of {joint} at path fraction "
        f"σ = {grid[k]:.3f} is {abs(tau[k, c]):.3f} N·m, over its {cap[c]:.3f} N·m limit "
        "even at rest"
    )
    return msg, info
