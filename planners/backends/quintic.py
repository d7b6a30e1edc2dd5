"""The paper's back-end: quintic time law s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ along the straight posture path.

With both ends at rest the path is only time-scaled, q(t) = Q(s(t/T)), so

    q̇ = V(τ) / T,   q̈ = A(τ) / T²,   q⃛ = Jk(τ) / T³,
    V = Q' s',   A = Q'' s'² + Q' s'',   Jk = Q''' s'³ + 3 Q'' s' s'' + Q' s'''

and the minimum T for each limit follows in closed form from one dense pass over τ:
``max|V| / v``, ``sqrt(max|A| / a)``, ``cbrt(max|Jk| / j)``. The torques of the body's
Newton–Euler wrench are ``τ = τ0 + τ2 / T²`` (τ0 at rest; τ2 = τ_s̈ s'' + τ_ṡ² s'², as every
dynamic term scales with 1/T²), so with w = 1/T the torque limit ``|τ0 + τ2 w²| ≤ τ_max`` and the
torque-speed line ``|τ0 + τ2 w²| + τ_stall |V| w / ω0 ≤ τ_stall`` are two quadratics in w per
sample, negative at w = 0; their first positive root bounds w, i.e. T from below (the smallest T
from which every longer one meets the limit). Each bound's peak is refined between grid
points (a parabola through each sampled peak, error O(h³)), so T is the continuous optimum to
~1e-9 relative, not a grid artefact; T is then raised by 1e-7 relative so that nothing exceeds.

With non-zero start rates (retargeting) the scaling breaks: each coordinate of (p, E) follows the
general quintic matching the start position, velocity and acceleration and ending at rest, and T
comes from a 1-D search (geometric scan, then bisection) with the shared verifier.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import partial
from typing import Any, ClassVar, Literal

import numpy as np

from ..errors import FieldError
from ..options import BackendOptions, option
from ..paths import PosturePath, quintic_s, unit_grid
from ..planning import (
    MAX_T,
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
    verification_grid,
)
from ..report import RATE_CHECKS
from ..robot import JOINT_NAMES
from ..trajectory import Trajectory, map_euler_motion
from ..verify import verify
from . import quintic_bounds
from .kit import (
    MIN_T,
    map_path,
    path_derivatives,
    start_euler_rates,
    straight_path,
)
from .quintic_bounds import PathSeries, duration_peaks
from .violation import check_straight_path, violation_message

DENSE = 401  # τ samples of the dense pass (peak refinement error ≤ 5e-8 relative, see tests)
SAFETY = 1e-7  # relative: T* (1 + SAFETY) covers the O(h³) peak refinement; ratio 1 − 1e-7


@dataclass(frozen=True)
class QuinticOptions(BackendOptions):
    t_search: Literal["closed_form", "iterative"] = option(
        "closed_form",
        help="quintic: how the minimal T is found: closed_form (time scaling, exact) or "
        "iterative (the paper: T += iterative_step until the check passes)",
    )
    iterative_step: float = option(
        0.01, ge=1e-4, le=10, help="quintic: step of the iterative T search (s)"
    )


def _time_law(tau: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s, s1, s2, _ = quintic_s(tau)
    return s, s1 / T, s2 / T**2


class QuinticBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="quintic",
        summary="the paper's quintic time law; exact minimal T in closed form (time scaling)",
        moving_start=True,
    )
    options: ClassVar[type[BackendOptions]] = QuinticOptions

    def warm_up(self) -> None:
        quintic_bounds.warm_up()  # the compiled bounds' pass: loaded at a worker's start

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        if not problem.start.at_rest:
            return _retarget(problem, deadline)
        violation = check_straight_path(problem)
        if violation is not None:
            return BackendOutput(
                Status.INFEASIBLE, None, violation_message(violation), {"violation": violation}
            )
        path = straight_path(problem)
        bounds = minimum_duration(problem, path)
        details: dict[str, Any] = {"bounds": bounds}
        T_min = bounds["T_min"]
        if "torque_at_rest" in bounds:
            r = bounds["torque_at_rest"]
            return BackendOutput(
                Status.LIMITS_TOO_TIGHT,
                None,
                f"no duration meets the limits: the quasi-static torque of {r['joint']} at path "
                f"fraction σ = {r['tau']:.3f} is {abs(r['value_nm']):.3f} N·m, over its "
                f"{r['limit_nm']:.3f} N·m limit even at rest; torque limits above "
                + ", ".join(f"{j} {v:.4g} N·m" for j, v in r["admitting_nm"].items())
                + " would admit it (with a longer T)",
                details,
            )
        opt, own = problem.options, problem.options.of(QuinticOptions)
        if not T_min <= MAX_T and opt.duration is None:  # also inf: a limit ~ 0 overflows
            why = (
                f"the minimal T is {T_min:.4g} s (set by {_binding_text(bounds['binding'])}), "
                f"past the longest transition planned ({MAX_T:g} s)"
            )
            details["bounds"] = {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                                 for k, v in bounds.items()}  # fmt: skip
            return BackendOutput(Status.LIMITS_TOO_TIGHT, None, why, details)
        if opt.duration is not None:
            T = opt.duration
            details["t_search"] = "fixed"
            details["min_feasible_T"] = T_min
        elif own.t_search == "iterative":
            found = iterative_search(problem, path, deadline)
            if found is None:
                return BackendOutput(
                    Status.BUDGET_EXCEEDED, None, "iterative T search ran out of budget", details
                )
            T, n_iter = found
            details.update(t_search="iterative", iterations=n_iter, step=own.iterative_step)
        else:
            T = T_min
            details["t_search"] = "closed_form"
        details["T"] = T
        motion = partial(_quintic_motion, problem, path, T)
        if opt.duration is not None and not bounds["null_move"] and not T >= T_min * (1 - 1e-9):
            b = bounds["binding"]
            return BackendOutput(
                Status.INFEASIBLE,
                message=f"T = {T:.4f} s is shorter than the minimum feasible {T_min:.4f} s "
                f"(set by {_binding_text(b)})",
                details=details,
                motion=motion,
                duration=T,
            )
        return BackendOutput(Status.OK, details=details, motion=motion, duration=T)


def _binding_text(b: dict[str, Any]) -> str:
    if b["joint"] is None:
        return str(b["limit"])
    return f"the {b['limit'].replace('_', '-')} limit of {b['joint']} at τ = {b['tau']:.3f}"


def _quintic_motion(
    problem: PlanningProblem, path: PosturePath, T: float, t: np.ndarray
) -> Trajectory:
    return map_path(problem, path, t, *_time_law(t / T, T)).trajectory


def minimum_duration(
    problem: PlanningProblem, path: PosturePath, engine: str = "compiled"
) -> dict[str, Any]:
    """Closed-form minimal T of the quintic along ``path`` (see the module docstring).

    Returns ``{velocity, acceleration, [jerk], [torque_speed], min_duration: T bounds in s,
    T_min, binding: {limit, joint, tau}}``; ``T_min`` is inf when quasi-static torques alone
    exceed the torque limits somewhere on the path. ``engine``: the form of the bounds' pass
    (:func:`planners.backends.quintic_bounds.duration_peaks`); both give the same T.
    """
    lim = problem.limits
    tau = unit_grid(DENSE)
    s, s1, s2, s3 = quintic_s(tau)
    jerk_on = bool(np.isfinite(lim.jerk).any())
    pd = path_derivatives(problem, path, s, third=jerk_on)
    support = problem.stance.support

    def joint(leg: int, j: int) -> str:  # full joint name
        return f"{support[leg]}.{JOINT_NAMES[j]}"

    torque_use = np.maximum(np.abs(pd.tau) / lim.torque, np.abs(pd.tau) / lim.tau_stall)
    if np.any(torque_use >= 1.0):  # at rest already: no duration helps
        k, leg, j = (int(i) for i in np.unravel_index(int(np.argmax(torque_use)), torque_use.shape))
        return {
            "torque": math.inf,
            "T_min": math.inf,
            "binding": {"limit": "torque", "joint": joint(leg, j), "tau": float(tau[k])},
            "torque_at_rest": {
                "joint": joint(leg, j),
                "tau": float(tau[k]),
                "value_nm": float(pd.tau[k, leg, j]),
                "limit_nm": float(min(lim.torque[j], lim.tau_stall[j])),
                # what would admit the goal: each joint type's torque limit (and stall torque)
                # above the largest quasi-static torque of its joints along the path
                "admitting_nm": {
                    JOINT_NAMES[i]: float(peak)
                    for i, peak in enumerate(np.abs(pd.tau).max(axis=(0, 1)))
                    if peak >= min(lim.torque[i], lim.tau_stall[i])
                },
            },
            "null_move": False,
        }

    d3 = (pd.d3 if pd.d3 is not None else np.zeros_like(pd.d2)) if jerk_on else None
    tau2 = pd.torques(s1, s2) - pd.tau  # the dynamic part at T = 1
    series = PathSeries(pd.d1, pd.d2, d3, pd.tau, tau2, (s1, s2, s3))
    peaks = duration_peaks(series, lim, engine)
    bounds: dict[str, Any] = {}
    T_best = problem.options.min_duration
    binding: dict[str, Any] = {"limit": "min_duration", "joint": None, "tau": None}
    for name, (T_name, (k, leg, j)) in peaks.items():
        bounds[name] = T_name
        if T_name > T_best:
            T_best = T_name
            binding = {"limit": name, "joint": joint(leg, j), "tau": float(tau[k])}
    bounds["min_duration"] = problem.options.min_duration
    if T_best > 0:  # a tiny motion still takes the shortest duration a servo can follow
        T_best = max(T_best, MIN_T)
    if T_best <= 0:  # start equals goal: nothing moves, any duration is feasible
        hold = max(problem.options.dt, problem.options.min_duration)  # any T would do
        return {**bounds, "T_min": hold, "binding": binding, "null_move": True}
    return {**bounds, "T_min": T_best * (1.0 + SAFETY), "binding": binding, "null_move": False}


def rate_checks_pass(problem: PlanningProblem, traj: Trajectory) -> bool:
    rep = verify(problem.robot, problem.stance, traj, problem.limits)
    return all(rep[c].passed for c in RATE_CHECKS)


def iterative_search(
    problem: PlanningProblem, path: PosturePath, deadline: float
) -> tuple[float, int] | None:
    """The paper's search: T = step, 2·step, … until every rate and torque check passes on the
    trajectory sampled at the dense τ grid. Returns (T, iterations), or None when the deadline
    passes first."""
    opt = problem.options
    step = opt.of(QuinticOptions).iterative_step
    T = max(step, math.ceil(opt.min_duration / step - 1e-12) * step)
    n = 0
    tau = np.linspace(0.0, 1.0, DENSE)  # checked densely: the output grid may be too coarse
    while time.perf_counter() < deadline:
        n += 1
        t = tau * T
        traj = map_path(problem, path, t, *_time_law(tau, T)).trajectory
        if rate_checks_pass(problem, traj):
            return T, n
        T += step
    return None


# ---- retargeting from a moving start ---------------------------------------------------------

_M = np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]])


def general_quintic(
    x0: np.ndarray, v0: np.ndarray, a0: np.ndarray, x1: np.ndarray, T: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per coordinate: x(0) = x0, ẋ(0) = v0, ẍ(0) = a0, x(T) = x1, ẋ(T) = ẍ(T) = 0.
    Vectors ``(d,)``, times ``(n,)`` → x, ẋ, ẍ ``(n, d)``."""
    c0, c1, c2 = x0, v0 * T, 0.5 * a0 * T**2
    rhs = np.stack([x1 - c0 - c1 - c2, -c1 - 2 * c2, -2 * c2])  # (3, d)
    c3, c4, c5 = np.linalg.solve(_M, rhs)
    tau = (t / T)[:, None]
    x = c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5))))
    xd = (c1 + tau * (2 * c2 + tau * (3 * c3 + tau * (4 * c4 + tau * 5 * c5)))) / T
    xdd = (2 * c2 + tau * (6 * c3 + tau * (12 * c4 + tau * 20 * c5))) / T**2
    return x, xd, xdd


def _retarget_trajectory(problem: PlanningProblem, T: float, t: np.ndarray) -> Trajectory:
    st, g = problem.start, problem.goal
    Ed0, Edd0 = start_euler_rates(problem)
    p, pd, pdd = general_quintic(st.position, st.velocity, st.acceleration, g.position, T, t)
    E, Ed, Edd = general_quintic(st.euler, Ed0, Edd0, g.euler, T, t)
    return map_euler_motion(problem.robot, problem.stance, t, p, pd, pdd, E, Ed, Edd).trajectory


def _retarget(problem: PlanningProblem, deadline: float) -> BackendOutput:
    opt = problem.options
    if opt.path != "euler":
        raise FieldError(
            ("options", "path"), "retargeting from a moving start supports 'euler' only"
        )
    details: dict[str, Any] = {"retarget": True}

    def feasible(T: float) -> bool:
        traj = _retarget_trajectory(problem, T, verification_grid(T))  # as plan() will
        return verify(problem.robot, problem.stance, traj, problem.limits).feasible

    if opt.duration is not None:
        T = opt.duration
        details["t_search"] = "fixed"
    else:
        T_lo, T_hi = max(opt.min_duration, 0.02), None
        prev = None
        T_try = T_lo
        n = 0
        while T_try < 60.0:
            if time.perf_counter() > deadline:
                return BackendOutput(Status.BUDGET_EXCEEDED, None, "T search ran out of budget")
            n += 1
            if feasible(T_try):
                T_hi = T_try
                break
            prev, T_try = T_try, T_try * 1.25
        if T_hi is None:
            return BackendOutput(
                Status.INFEASIBLE,
                None,
                "no T up to 60 s gives a feasible retargeting quintic",
                details,
            )
        lo = prev if prev is not None else T_hi
        while prev is not None and T_hi - lo > 1e-4 * T_hi:
            if time.perf_counter() > deadline:
                break
            n += 1
            mid = 0.5 * (lo + T_hi)
            if feasible(mid):
                T_hi = mid
            else:
                lo = mid
        T = T_hi
        details.update(t_search="scan+bisection", evaluations=n)
    details["T"] = T
    motion = partial(_retarget_trajectory, problem, T)
    return BackendOutput(Status.OK, details=details, motion=motion, duration=T)
