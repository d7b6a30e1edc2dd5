"""Back-end ``toppra``: time-optimal reparameterisation (TOPP-RA) of the straight posture path.

The path is the one the quintic follows (Euler-linear or geodesic, with translation), σ ∈ [0, 1].
toppra gets the **exact** joint path of the support legs — q(σ), q'(σ), q''(σ) from the
project's IK and analytic differential mapping — through :class:`JointPath`, a subclass of its
``AbstractGeometricPath``; no spline is fitted through samples.

Constraints, per support joint: |q̇| ≤ v_max, |q̈| ≤ a_max (toppra's interpolation
discretisation), and on the Newton–Euler torques, which are affine in (u, x) = (s̈, ṡ²),
τ = τ0 + τ_s̈ u + τ_ṡ² x, the torque limit |τ| ≤ τ_max and the torque-speed line
|τ| + κ √x ≤ τ_stall (κ = τ_stall |q'| / ω0), as one of toppra's canonical linear constraints
(collocation). √x is not linear: it is replaced by its tangent at a reference x_r,
(x + x_r) / (2 √x_r) ≥ √x — conservative everywhere, exact at x_r. The first x_r is the profile
of the velocity limit and the torque-speed line at rest; each round then re-linearises at the
profile just found, which stays feasible, so T only shrinks; rounds stop when T changes by less
than 1e-4 (``details.round_log``). A jerk limit
cannot be honoured by TOPP-RA: a request with one is refused (:class:`FieldError` on
``limits.jerk``).

Output: toppra's gridpoint profile ṡ_i, with constant path acceleration on each segment, is
evaluated in closed form per segment and vectorised over samples (s(t), ṡ, s̈), and the joints
come from the exact path: q = Q(s), q̇ = Q' ṡ, q̈ = Q'' ṡ² + Q' s̈. The path acceleration steps
at the gridpoints, so the motion declares those instants as ``breaks`` for the verifier.

Never over a limit: between gridpoints toppra's constraints are not enforced, so the back-end
checks the rate limits on the verifier's own grid and, where one is exceeded, tightens that
limit by the measured overshoot (plus 0.01 %) and solves again, a bounded number of rounds
within the budget; ``details`` gives the rounds and the final scales. Every limit starts 2e-5
tighter than given, the usual overshoot between gridpoints, so that one round mostly does.

Gridpoints: ``options.gridpoints`` stages (default 200), uniform in σ (toppra's own proposal
calls the path once per candidate point in Python, which costs more than the whole solve).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import cache
from typing import Any, ClassVar

import numpy as np

from ..limits import Limits
from ..paths import PosturePath
from ..planning import (
    BackendInfo,
    BackendOutput,
    FieldError,
    PlanningProblem,
    Status,
    list_backends,
    verification_grid,
)
from ..robot import JOINT_NAMES
from ..trajectory import Trajectory
from ._common import (
    check_straight_path,
    map_path,
    path_derivatives,
    start_path_speed,
    straight_path,
    violation_message,
)

DEFAULT_GRIDPOINTS = 200
MAX_ROUNDS = 10
X_REF_FLOOR = 1e-8  # (1/s²) the smallest ṡ² the torque-speed line is linearised at
OVERSHOOT_MARGIN = 1e-4  # relative, added to each measured overshoot when tightening
PRE_TIGHTEN = 2e-5  # relative: the usual overshoot between gridpoints, so one round mostly does
MIN_T = 1e-3  # s, as the quintic's


def _toppra() -> Any:
    import toppra  # heavy (imports matplotlib): only here, loaded at worker warm-up
    import toppra.algorithm
    import toppra.constraint

    return toppra


class JointPath:
    """The exact joint path of the support legs, σ ∈ [0, 1] → ``(dof,)`` (dof = 3 m), as a
    toppra geometric path (:func:`joint_path` makes it a subclass of toppra's
    ``AbstractGeometricPath``). Evaluations are cached per σ array: toppra asks for orders 0, 1
    and 2 at the same gridpoints."""

    def __init__(self, problem: PlanningProblem, path: PosturePath) -> None:
        self.problem, self.path = problem, path
        self.m = problem.stance.n
        self._key: np.ndarray | None = None
        self._val: tuple[np.ndarray, ...] = ()
        self.tau: np.ndarray | None = None

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', q'', τ0) at ``s (k,)``, each ``(k, dof)`` (τ0: torques at rest)."""
        q, d1, d2, tau, _, _ = self._evaluate(s)
        return q, d1, d2, tau

    def torque_terms(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """τ0, τ_s̈, τ_ṡ² ``(k, dof)``: τ = τ0 + τ_s̈ s̈ + τ_ṡ² ṡ²."""
        _, _, _, tau0, tau_a, tau_b = self._evaluate(s)
        return tau0, tau_a, tau_b

    def _evaluate(self, s: np.ndarray) -> tuple[np.ndarray, ...]:
        if self._key is None or self._key.shape != s.shape or not np.array_equal(self._key, s):
            pd = path_derivatives(self.problem, self.path, s)
            assert pd.q is not None and pd.tau_sdd is not None and pd.tau_sd2 is not None
            k = len(s)
            self._key = s.copy()
            self._val = tuple(
                a.reshape(k, -1) for a in (pd.q, pd.d1, pd.d2, pd.tau, pd.tau_sdd, pd.tau_sd2)
            )
        return self._val

    def __call__(self, path_positions: Any, order: int = 0) -> np.ndarray:
        s = np.asarray(path_positions, dtype=float)
        out = self.evaluate(np.atleast_1d(s))[order]
        return out[0] if s.ndim == 0 else out

    @property
    def dof(self) -> int:
        return 3 * self.m

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, 1.0])


@cache
def _torque_constraint_class() -> type:
    """toppra's canonical linear constraint for |τ0 + τ_s̈ u + τ_ṡ² x| ≤ τ_max (u = s̈, x = ṡ²)."""
    base = _toppra().constraint.linear_constraint.LinearConstraint

    class TorqueConstraint(base):  # type: ignore[misc, valid-type]
        """Rows ±τ ≤ τ_max and ±τ + κ (x + x_r) / (2 √x_r) ≤ τ_stall (module docstring);
        ``kappa`` and ``x_ref`` per gridpoint, None without a torque-speed line."""

        def __init__(self, jp: JointPath, cap: np.ndarray, stall: np.ndarray | None,
                     kappa: np.ndarray | None, x_ref: np.ndarray | None) -> None:  # fmt: skip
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
def _joint_path_class() -> type:
    return type("JointPath", (JointPath, _toppra().interpolator.AbstractGeometricPath), {})


def joint_path(problem: PlanningProblem, path: PosturePath) -> JointPath:
    """A :class:`JointPath` that toppra accepts as its geometric path."""
    cls: type[JointPath] = _joint_path_class()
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


class ToppraBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="toppra",
        summary="time-optimal (TOPP-RA) along the straight posture path under joint velocity, "
        "acceleration and torque-speed limits; no jerk limit",
        moving_start=True,  # only along the path (else refused, pointing to ruckig)
        jerk_limits=False,
    )

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        lim, opt = problem.limits, problem.options
        if np.isfinite(lim.jerk).any():
            others = [b.name for b in list_backends() if b.jerk_limits and not b.baseline]
            raise FieldError(("limits", "jerk"), "TOPP-RA cannot honour a jerk limit; back-ends "
                             f"that do: {', '.join(others)}")  # fmt: skip
        path = straight_path(problem)
        sd0 = start_path_speed(problem, path)
        violation = check_straight_path(problem)
        if violation is not None:
            return BackendOutput(
                Status.INFEASIBLE, None, violation_message(violation), {"violation": violation}
            )
        n_grid = opt.gridpoints or DEFAULT_GRIDPOINTS
        grid = np.linspace(0.0, 1.0, n_grid + 1)
        jp = joint_path(problem, path)
        q, d1, _, tau = jp.evaluate(grid)
        details: dict[str, Any] = {
            "gridpoints": {"stages": n_grid, "rule": "uniform in σ (options.gridpoints)"},
        }
        if not np.any(d1) and not np.any(q[-1] - q[0]):  # nothing moves
            return _hold(problem, path, details)
        too_tight = _torque_at_rest(problem, grid, tau)
        if too_tight is not None:
            return BackendOutput(Status.LIMITS_TOO_TIGHT, None, too_tight[0],
                                 {**details, "torque_at_rest": too_tight[1]})  # fmt: skip
        scale = dict.fromkeys(("velocity", "acceleration", "torque", "torque_speed"),
                              1.0 - PRE_TIGHTEN)  # fmt: skip
        rounds: list[dict[str, Any]] = []
        toppra = _toppra()
        profile: Profile | None = None
        data: Any = None
        # where the torque-speed line is linearised first: the profile its value at rest allows
        with np.errstate(divide="ignore"):
            v_rest = _velocity_bounds(lim, jp.m, tau, scale)
            x_ref = np.min(np.where(np.abs(d1) > 0, (v_rest / np.abs(d1)) ** 2, np.inf), axis=1)
        x_ref = np.clip(x_ref, X_REF_FLOOR, 1e6)
        best: Profile | None = None
        while len(rounds) < MAX_ROUNDS:
            if time.perf_counter() > deadline:
                if best is not None:
                    break
                return BackendOutput(Status.BUDGET_EXCEEDED, None,
                                     f"budget ran out after {len(rounds)} TOPP-RA rounds",
                                     {**details, "rounds": rounds})  # fmt: skip
            try:
                instance = toppra.algorithm.TOPPRA(
                    _constraints(toppra, jp, lim, grid, tau, scale, x_ref), jp, gridpoints=grid,
                    solver_wrapper="seidel",
                )  # fmt: skip
                _, sd_vec, _ = instance.compute_parameterization(sd0, 0.0)  # sdd, sd, v
            except (TypeError, ValueError, ArithmeticError, RuntimeError) as e:
                # toppra signals some failures with `raise "string"` (a TypeError)
                return BackendOutput(Status.SOLVER_FAILED, None, f"toppra failed: {e!s}",
                                     {**details, "rounds": rounds})  # fmt: skip
            data = instance.problem_data
            code = str(getattr(data.return_code, "name", data.return_code))
            if sd_vec is None or not np.all(np.isfinite(sd_vec)):
                why = ("the start's path velocity is not controllable" if sd0 > 0
                       else "no time parameterisation meets the limits")  # fmt: skip
                return BackendOutput(
                    Status.INFEASIBLE, None, f"toppra: {why} ({code})",
                    {**details, "rounds": rounds, "return_code": code},
                )  # fmt: skip
            profile = Profile.of(grid, np.asarray(sd_vec, dtype=float))
            if profile.duration < MIN_T:
                profile = profile.scaled(MIN_T / profile.duration)
            used = _ratios(jp, lim, profile)
            over = {k: v for k, v in used.items() if v > 1.0}
            rounds.append({"T": profile.duration, "scale": dict(scale), "overshoot": over})
            if over:
                for name, ratio in over.items():
                    scale[name] /= ratio * (1.0 + OVERSHOOT_MARGIN)
                continue
            gain = math.inf if best is None else best.duration - profile.duration
            if best is None or profile.duration < best.duration:
                best = profile
            if used.get("torque_speed", 0.0) < 0.99 or gain <= 1e-4 * profile.duration:
                break  # the line is not what binds, or re-linearising no longer gains
            x_ref = np.clip(profile.sd**2, X_REF_FLOOR, 1e6)  # re-linearise where it now runs
        if best is None:
            return BackendOutput(Status.SOLVER_FAILED, None,
                                 f"a limit was still exceeded after {MAX_ROUNDS} tightening rounds",
                                 {**details, "rounds": rounds})  # fmt: skip
        profile = best
        T_opt = profile.duration
        details.update(rounds=len(rounds), round_log=rounds, scale=scale, T_optimal=T_opt,
                       phase_plane=_phase_plane(grid, data, profile, d1, _velocity_bounds(
                           lim, jp.m, tau, scale)))  # fmt: skip
        if opt.duration is not None:
            if opt.duration < T_opt * (1.0 - 1e-9):
                details["min_feasible_T"] = T_opt
                return BackendOutput(Status.INFEASIBLE, None,
                                     f"T = {opt.duration:.4f} s is shorter than the time-optimal "
                                     f"{T_opt:.4f} s on this path", details)  # fmt: skip
            profile = profile.scaled(opt.duration / T_opt)  # uniform time scaling keeps limits
            details["t_search"] = "fixed: the optimal profile scaled uniformly in time"
        elif opt.min_duration > T_opt:
            profile = profile.scaled(opt.min_duration / T_opt)
            details["t_search"] = "min_duration: the optimal profile scaled uniformly in time"
        else:
            details["t_search"] = "time-optimal"
        details["T"] = profile.duration
        return BackendOutput(
            Status.OK, details=details, motion=_Motion(problem, path, profile),
            duration=profile.duration, n_breaks=len(profile.u) - 1,
        )  # fmt: skip


class _Motion:
    """q(s(t)) on the exact path from the closed-form profile; acceleration steps at the
    gridpoints' instants, declared as ``breaks``."""

    def __init__(self, problem: PlanningProblem, path: PosturePath, profile: Profile) -> None:
        self.problem, self.path, self.profile = problem, path, profile

    def __call__(self, t: np.ndarray) -> Trajectory:
        s, sd, sdd = self.profile.at(t)
        traj = map_path(self.problem, self.path, t, s, sd, sdd).trajectory
        return replace(traj, breaks=self.profile.t[1:-1])


def _velocity_bounds(
    lim: Limits, m: int, tau: np.ndarray, scale: dict[str, float], with_speed_line: bool = True
) -> np.ndarray:
    """(N+1, dof) the velocity limit at each gridpoint: min(v_max, ω0 (1 − |τ0(σ)| / τ_stall))
    (with the torque-speed line at rest), or v_max alone."""
    v = np.tile(lim.velocity, m) * scale["velocity"]
    if not with_speed_line or not np.isfinite(lim.omega_no_load).any():
        return np.broadcast_to(v, tau.shape)
    w0, stall = np.tile(lim.omega_no_load, m), np.tile(lim.tau_stall, m)
    return np.minimum(v, w0 * (1.0 - np.abs(tau) / stall) * scale["torque_speed"])


def _constraints(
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
    v_grid = _velocity_bounds(lim, m, tau, scale, with_speed_line=False)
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
        toppra.constraint.JointAccelerationConstraint(
            np.stack([-a, a], axis=-1),
            discretization_scheme=toppra.constraint.DiscretizationType.Interpolation,
        ),
    ]
    speed_line = np.isfinite(lim.omega_no_load).any()
    if np.isfinite(lim.torque).any() or speed_line:
        cap = np.tile(np.where(np.isfinite(lim.torque), lim.torque, 1e9), m) * scale["torque"]
        stall = kappa = None
        if speed_line:
            _, d1, _, _ = jp.evaluate(grid)
            stall = np.tile(lim.tau_stall, m) * scale["torque_speed"]
            kappa = np.abs(d1) * np.tile(lim.tau_stall / lim.omega_no_load, m)
        out.append(_torque_constraint_class()(jp, cap, stall, kappa, x_ref))
    return out


def _ratios(jp: JointPath, lim: Limits, profile: Profile) -> dict[str, float]:
    """Worst ratio of each rate limit on the verifier's grid (> 1: over), by name: the verifier's
    own numbers (the same q̇ = Q' ṡ, q̈ = Q'' ṡ² + Q' s̈ and Newton–Euler τ at the same
    instants), without its position, clearance, drift and consistency work."""
    t = verification_grid(profile.duration, len(profile.u) - 1)
    s, sd, sdd = profile.at(t)
    _, d1, d2, _ = jp.evaluate(s)
    tau0, tau_a, tau_b = jp.torque_terms(s)
    tau = tau0 + tau_a * sdd[:, None] + tau_b * (sd * sd)[:, None]
    m = jp.m
    qd = d1 * sd[:, None]
    qdd = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
    ratios = {
        "velocity": float(np.max(np.abs(qd) / np.tile(lim.velocity, m))),
        "acceleration": float(np.max(np.abs(qdd) / np.tile(lim.acceleration, m))),
    }
    if np.isfinite(lim.torque).any():
        ratios["torque"] = float(np.max(np.abs(tau) / np.tile(lim.torque, m)))
    if np.isfinite(lim.omega_no_load).any():
        cap = np.tile(lim.tau_stall, m) * (1.0 - np.abs(qd) / np.tile(lim.omega_no_load, m))
        with np.errstate(divide="ignore"):
            ratios["torque_speed"] = float(np.max(np.where(cap > 0, np.abs(tau) / cap, np.inf)))
    return ratios


def _torque_at_rest(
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
    info = {"joint": joint, "sigma": float(grid[k]), "value_nm": float(tau[k, c]),
            "limit_nm": float(cap[c])}  # fmt: skip
    msg = (f"no timing meets the limits: the quasi-static torque of {joint} at path fraction "
           f"σ = {grid[k]:.3f} is {abs(tau[k, c]):.3f} N·m, over its {cap[c]:.3f} N·m limit "
           "even at rest")  # fmt: skip
    return msg, info


def _phase_plane(
    grid: np.ndarray, data: Any, profile: Profile, d1: np.ndarray, v_grid: np.ndarray
) -> dict[str, Any]:
    """σ grid; the maximum velocity curve of the velocity and torque-speed limits,
    min_j v_j(σ) / |q'_j(σ)|; the controllable set's upper bound from toppra (what the end at
    rest and the acceleration limits allow); and the chosen ṡ(σ)."""
    with np.errstate(divide="ignore"):
        mvc = np.min(np.where(np.abs(d1) > 0, v_grid / np.abs(d1), np.inf), axis=1)
    K = getattr(data, "K", None)
    ctrl = np.sqrt(np.maximum(K[:, 1], 0.0)) if K is not None else np.full(len(grid), np.nan)
    return {
        "sigma": grid.tolist(),
        "sd_max": [v if math.isfinite(v) else None for v in mvc.tolist()],
        "sd_controllable": ctrl.tolist(),
        "sd": profile.sd.tolist(),
    }


def _hold(problem: PlanningProblem, path: PosturePath, details: dict[str, Any]) -> BackendOutput:
    """Zero motion: hold the start for max(dt, min_duration) or the requested duration."""
    opt = problem.options
    T = opt.duration if opt.duration is not None else max(opt.dt, opt.min_duration)

    def motion(t: np.ndarray) -> Trajectory:
        z = np.zeros_like(t)
        return map_path(problem, path, t, z, z, z).trajectory

    details.update(T=T, null_move=True, t_search="hold")
    return BackendOutput(Status.OK, details=details, motion=motion, duration=T)
