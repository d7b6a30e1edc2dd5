"""The back-end kit: what every back-end uses, written once (docs/architecture.md).

- the straight posture path, its joint motion and unit-speed derivatives, and its feasibility
  (the first violation, in words and numbers);
- :func:`hold`: the plan of a null move (start = goal, at rest);
- :data:`MIN_T`: the shortest transition any back-end plans;
- :data:`INF`: the finite stand-in for an infinite limit or ratio where a solver needs a number;
- :func:`rescale`: the one tighten-and-retry rule for limits measured over after a round;
  :func:`refining`: rounds written as a generator of outputs, each verified by plan() and its
  report sent back (``BackendOutput.refine``);
- :func:`rate_ratios`: the share of each rate limit a motion uses, computed by the verifier's own
  check functions, so a back-end reads its rates exactly as the verifier will;
  :func:`report_ratios`: the same shares read off a verifier's report (a back-end that refines).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import engines
from ..errors import FieldError
from ..limits import Limits
from ..paths import BodyMotion, PosturePath
from ..planning import BackendOutput, PlanningProblem, Status
from ..report import SCALE_OF_CHECK as SCALE_OF_CHECK
from ..report import FeasibilityReport
from ..robot import JOINT_NAMES
from ..rotations import (
    euler_accels_to_omega_dot,
    euler_rate_matrix,
    euler_to_matrix,
)
from ..statics import support_torques
from ..trajectory import MappedMotion, Trajectory, joint_motion, map_body_motion
from ..verify import rate_ratio, torque_speed_ratio

# the straight path and its first violation (planners.backends.violation), part of the kit
from .violation import CLOSEST_BACKOFF as CLOSEST_BACKOFF
from .violation import check_straight_path as check_straight_path
from .violation import describe_failures as describe_failures
from .violation import failure_values as failure_values
from .violation import straight_path as straight_path
from .violation import violation_message as violation_message

MIN_T = 1e-3  # s: the shortest transition planned (as the API's duration floor)
INF = 1e9  # stands for an infinite limit or ratio where a solver or a scale needs a number
TIGHTEN_MARGIN = 1e-3  # relative, added to each measured overshoot by :func:`rescale`


def map_path(
    problem: PlanningProblem,
    path: PosturePath,
    t: np.ndarray,
    s: np.ndarray,
    sd: np.ndarray,
    sdd: np.ndarray,
) -> MappedMotion:
    """Joint motion along ``path`` for the path parameter s(t) and its derivatives ``(n,)``."""
    return map_motion(problem, t, path.motion(s, sd, sdd))


def map_motion(problem: PlanningProblem, t: np.ndarray, m: BodyMotion) -> MappedMotion:
    """Joint motion for the sampled body motion ``m`` at times ``t (n,)``."""
    return map_body_motion(
        problem.robot,
        problem.stance,
        t,
        m.position,
        m.velocity,
        m.acceleration,
        m.R,
        m.omega,
        m.omega_dot,
        m.euler,
    )


@dataclass(frozen=True)
class PathDerivatives:
    """Along the path at parameters ``s (k,)``: Q' = dq/ds, Q'' = d²q/ds² ``(k, m, 3)``, the
    joint torques, and Q''' (None unless asked for).

    Torques are affine in (s̈, ṡ²) for the Newton–Euler wrench of the body (docs/verifier.md):
    ``τ = tau + tau_sdd s̈ + tau_sd2 ṡ²``, with ``tau`` the quasi-static (at rest) torques,
    all ``(k, m, 3)`` N·m, from the verifier's minimum-norm distribution."""

    s: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    tau: np.ndarray
    d3: np.ndarray | None = None
    q: np.ndarray | None = None  # (k, m, 3) the joint path itself
    tau_sdd: np.ndarray | None = None
    tau_sd2: np.ndarray | None = None

    def torques(self, sd: np.ndarray, sdd: np.ndarray) -> np.ndarray:
        """τ ``(k, m, 3)`` for path rates ṡ, s̈ ``(k,)`` (or broadcastable)."""
        if self.tau_sdd is None or self.tau_sd2 is None:
            raise TypeError("these path derivatives were made without their torque terms")
        sd, sdd = (np.asarray(a, dtype=float)[..., None, None] for a in (sd, sdd))
        return self.tau + self.tau_sdd * sdd + self.tau_sd2 * sd * sd


def path_derivatives(
    problem: PlanningProblem, path: PosturePath, s: np.ndarray, *, third: bool = False
) -> PathDerivatives:
    """Unit-speed derivatives of the joint path: mapping with ṡ = 1, s̈ = 0 gives q̇ = Q', q̈ = Q''.

    Q''' (for jerk) is a central difference of the analytic Q'' with step 1e-4 in s (error
    O(1e-8) relative). Torques come from the same wrench and distribution the verifier uses
    (:func:`planners.statics.support_torques`, in one compiled pass for the three wrenches).
    """
    one, zero = np.ones_like(s), np.zeros_like(s)
    b = path.motion(s, one, zero)  # ṡ = 1: the joint path's derivatives, the ṡ² part of τ
    q, qd, qdd, _, J = _joints_of(problem, b)
    R, p = b.R, b.position  # b.R: the rotations mapped, not rebuilt from E
    # the s̈ = 1, ṡ = 0 motion needs no second mapping: its accelerations are the ṡ = 1 rates,
    # v̇ = p' s̈ and ω̇ = ω' s̈ (the ṡ² terms vanish with ṡ)
    # the three wrenches (at rest, ṡ = 1, s̈ = 1) through one distribution, stacked (3 k)
    still = np.zeros_like(p)
    tau, tau_b, tau_a = support_torques(
        problem.robot,
        problem.stance.feet_world,
        p,
        R,
        J,
        np.concatenate([still, b.acceleration, b.velocity]),
        np.concatenate([still, b.omega, still]),
        np.concatenate([still, b.omega_dot, b.omega]),
    ).reshape((3, *J.shape[:-1]))
    tau_sd2, tau_sdd = tau_b - tau, tau_a - tau
    d3 = None
    if third:
        h = 1e-4
        hi = _joints_of(problem, path.motion(s + h, one, zero))[2]
        lo = _joints_of(problem, path.motion(s - h, one, zero))[2]
        d3 = (hi - lo) / (2 * h)
    return PathDerivatives(s, qd, qdd, tau, d3, q, tau_sdd, tau_sd2)


def _joints_of(problem: PlanningProblem, b: BodyMotion) -> tuple[np.ndarray, ...]:
    """q, q̇, q̈, reachable and J of the support legs for body motion ``b`` (no trajectory)."""
    motion = (b.position, b.velocity, b.acceleration, b.R, b.omega, b.omega_dot)
    return joint_motion(problem.robot, problem.stance, *motion)


def start_path_speed(problem: PlanningProblem, path: PosturePath) -> float:
    """ṡ0 ≥ 0 when the start moves along the straight path (rates parallel to its tangent, no
    acceleration); 0 at rest. Raises :class:`FieldError` on ``start`` otherwise."""
    st = problem.start
    if st.at_rest:
        return 0.0
    if np.any(st.acceleration) or np.any(st.omega_dot):
        raise FieldError(
            ("start",),
            "this back-end starts on the path with zero path "
            "acceleration: start.acceleration and start.omega_dot must be 0; "
            "use backend 'ruckig' for any moving start",
        )
    R0 = euler_to_matrix(path.E0)
    if path.kind == "euler":
        W = euler_rate_matrix(path.E0)
        ang, tangent = np.linalg.solve(W, st.omega), path.E1 - path.E0
    else:
        from scipy.spatial.transform import Rotation

        rho = Rotation.from_matrix(R0.T @ euler_to_matrix(path.E1)).as_rotvec()
        ang, tangent = st.omega, R0 @ rho
    v = np.concatenate([st.velocity, ang])
    d = np.concatenate([path.p1 - path.p0, tangent])
    dd = float(d @ d)
    sd0 = float(v @ d) / dd if dd > 0 else 0.0
    if dd == 0 or sd0 < 0 or np.linalg.norm(v - sd0 * d) > 1e-9 * (1.0 + np.linalg.norm(v)):
        raise FieldError(
            ("start",),
            "the start rates are not along the straight path to the "
            "goal (this back-end can only continue along it); use backend "
            "'ruckig' for any moving start",
        )
    return sd0


@dataclass(frozen=True)
class PostureEnds:
    """The posture coordinates x = (ψ, θ, φ[, x, y, z]) at the start, with their rates ẋ, ẍ, and
    at the goal: ``d`` = 6 when the body translates (the goal moves it or the start has a
    translational rate), else 3; vectors ``(d,)``."""

    x0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    x1: np.ndarray

    @property
    def d(self) -> int:
        return len(self.x0)

    @classmethod
    def of(cls, problem: PlanningProblem) -> PostureEnds:
        st, g = problem.start, problem.goal
        Ed0, Edd0 = start_euler_rates(problem)
        translate = bool(
            np.any(g.position != st.position) or np.any(st.velocity) or np.any(st.acceleration)
        )
        d = 6 if translate else 3
        return cls(
            np.concatenate([st.euler, st.position])[:d],
            np.concatenate([Ed0, st.velocity])[:d],
            np.concatenate([Edd0, st.acceleration])[:d],
            np.concatenate([g.euler, g.position])[:d],
        )


def start_euler_rates(problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
    """Ė0 = W⁻¹ ω0 and Ë0 = W⁻¹ (ω̇0 − Ẇ Ė0) at the start pose."""
    st = problem.start
    if abs(math.cos(st.euler[1])) < 1e-6:
        raise FieldError(
            ("start", "euler"), "pitch at ±90° is an Euler singularity; rates are undefined there"
        )
    if st.at_rest:  # both are zero: nothing to solve
        return np.zeros(3), np.zeros(3)
    W = euler_rate_matrix(st.euler)
    Ed = np.linalg.solve(W, st.omega)
    Wd_Ed = euler_accels_to_omega_dot(st.euler, Ed, np.zeros(3))
    Edd = np.linalg.solve(W, st.omega_dot - Wd_Ed)
    return Ed, Edd


def hold_duration(problem: PlanningProblem) -> float:
    """T of a null move: the requested duration, else max(dt, min_duration)."""
    opt = problem.options
    return opt.duration if opt.duration is not None else max(opt.dt, opt.min_duration)


def is_null_move(problem: PlanningProblem) -> bool:
    """The start is at rest and equals the goal: nothing moves."""
    st, g = problem.start, problem.goal
    return bool(
        st.at_rest and np.array_equal(st.position, g.position) and np.array_equal(st.euler, g.euler)
    )


def hold(problem: PlanningProblem, details: dict[str, Any] | None = None) -> BackendOutput:
    """The plan of a null move: the start held at rest for :func:`hold_duration`."""
    T = hold_duration(problem)
    path = straight_path(problem)

    def motion(t: np.ndarray) -> Trajectory:
        z = np.zeros_like(t)
        return map_path(problem, path, t, z, z, z).trajectory

    info = {**(details or {}), "T": T, "null_move": True, "t_search": "hold"}
    return BackendOutput(Status.OK, details=info, motion=motion, duration=T)


def rescale(
    scale: dict[str, float],
    ratios: dict[str, float],
    *,
    relax: bool = False,
    aim: float = 1.0 / (1.0 + TIGHTEN_MARGIN),
) -> dict[str, float]:
    """The one tighten-and-retry rule. Each limit class whose measured ratio r (share of the
    limit used, > 1 over) is over 1 has its scale divided by r (1 + :data:`TIGHTEN_MARGIN`),
    so the next round lands just inside it. With ``relax`` (every ratio ≤ 1), every class is
    moved towards ``aim`` of its own limit instead: its scale times aim / r (r floored at
    1e-3; the default aim is the tightening's landing point). Returns what was over."""
    over = {k: r for k, r in ratios.items() if r > 1.0}
    for name, r in ratios.items():
        if r > 1.0:
            scale[name] /= r * (1.0 + TIGHTEN_MARGIN)
        elif relax:
            scale[name] *= aim / max(r, 1e-3)
    return over


# a back-end's rounds: each output is yielded for plan() to verify, the generator is sent its
# report, and it returns None (the last output verified stands) or a last output to give
Refinements = Generator[BackendOutput, FeasibilityReport, "BackendOutput | None"]


def refining(rounds: Refinements) -> BackendOutput:
    """The first output of ``rounds``, which refines: plan() verifies it and sends the report
    on (:func:`planners.planning.verified`), each next output refines in turn, and the output
    ``rounds`` returns, if any, is given as it is (a failure, or an output to verify again)."""

    def step(report: FeasibilityReport | None) -> BackendOutput | None:
        try:
            out = next(rounds) if report is None else rounds.send(report)
        except StopIteration as stop:
            last: BackendOutput | None = stop.value
            return last
        return replace(out, refine=lambda dense, rep, deadline: step(rep))

    first = step(None)
    if first is None:
        raise TypeError("a back-end's rounds ended before their first output")
    return first


def rate_ratios(
    t: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    tau: np.ndarray | None,
    lim: Limits,
    *,
    jerk_limit: np.ndarray | None = None,
    qddd: np.ndarray | None = None,
) -> dict[str, float]:
    """Worst share used of each rate limit over samples ``t (n,)`` of joint rates ``qd, qdd``
    and torques ``tau`` (``(n, m, 3)``), by the verifier's own ratio functions (as its checks
    compute them): ``velocity``, ``acceleration``, ``jerk`` (the jerk ``qddd`` where the caller
    has it exactly, else numerical from q̈ as the verifier's, against ``jerk_limit`` or the
    limits' own), ``torque`` and ``torque_speed``; a class without a finite limit is left out.
    A NaN sample counts as :data:`INF`."""
    ratios: dict[str, np.ndarray] = {}
    if np.isfinite(lim.velocity).any():
        ratios["velocity"] = rate_ratio(qd, lim.velocity)
    if np.isfinite(lim.acceleration).any():
        ratios["acceleration"] = rate_ratio(qdd, lim.acceleration)
    jl = lim.jerk if jerk_limit is None else jerk_limit
    if qddd is not None and np.isfinite(jl).any():
        ratios["jerk"] = rate_ratio(qddd, jl)
    if tau is not None and np.isfinite(lim.torque).any():
        ratios["torque"] = rate_ratio(tau, lim.torque)
    if tau is not None and np.isfinite(lim.omega_no_load).any():
        ratios["torque_speed"] = torque_speed_ratio(tau, qd, lim)
    out = {k: capped(float(np.max(r))) for k, r in ratios.items()}  # NaN propagates: over
    if qddd is None:
        out.update(jerk_ratio(t, qdd, jl))
    return out


def jerk_ratio(
    t: np.ndarray, qdd: np.ndarray, limit: np.ndarray, engine: str = "compiled"
) -> dict[str, float]:
    """``{"jerk": worst share}`` of the numerical jerk of q̈ ``(n, m, 3)`` at samples ``t (n,)``,
    as the verifier computes it (second order at the ends too), against ``limit (3,)``; empty
    where no limit is finite or fewer than three samples exist. ``engine="compiled"``: in one
    pass (:func:`planners.verify_kernel.jerk_peak`), no jerk array made; ``"numpy"``: by
    np.gradient; tests require the same share."""
    if not (np.isfinite(limit).any() and len(t) >= 3):
        return {}
    if engines.compiled(engine) and qdd.ndim == 3:
        from ..verify_kernel import jerk_peak

        t_, qdd_, limit_ = engines.kernel_arrays(t, qdd, limit)
        return {"jerk": capped(float(jerk_peak(t_, qdd_, limit_)))}
    jerk = np.gradient(qdd, t, axis=0, edge_order=2)
    return {"jerk": capped(float(np.max(rate_ratio(jerk, limit))))}


def capped(ratio: float) -> float:
    """A worst ratio as a scale reads it: NaN or infinite as :data:`INF`, at most INF."""
    return INF if not math.isfinite(ratio) else min(ratio, INF)


def report_ratios(report: FeasibilityReport) -> dict[str, float]:
    """Worst share used of each rate limit class, by name (as :func:`rate_ratios`), from the
    verifier's report: a check skipped for want of a limit is left out, and a NaN or infinite
    ratio counts as :data:`INF`."""
    return {
        SCALE_OF_CHECK[c.name]: capped(c.worst.ratio)
        for c in report
        if c.name in SCALE_OF_CHECK and c.status != "skipped" and c.worst is not None
    }


def rest_to_rest_bound(problem: PlanningProblem, dq: np.ndarray) -> tuple[float, str, str]:
    """A lower bound on the duration of any motion that moves the joints by ``dq (m, 3)`` from
    rest to rest: per joint |Δq| / v, 2 √(|Δq| / a) and ∛(32 |Δq| / j) (each limit's bang-bang
    profile alone). Returns (T, the limit's check name, the joint)."""
    lim, support = problem.limits, problem.stance.support
    D = np.abs(np.asarray(dq, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        bounds = {
            "joint_velocity": D / lim.velocity,
            "joint_acceleration": 2.0 * np.sqrt(D / lim.acceleration),
            "joint_jerk": np.cbrt(32.0 * D / lim.jerk),
        }
    best = (0.0, "", "")
    for name, b in bounds.items():
        b = np.where(D > 0, b, 0.0)
        k = np.unravel_index(int(np.nanargmax(b)), b.shape)
        if float(b[k]) > best[0]:
            best = (float(b[k]), name, f"{support[k[0]]}.{JOINT_NAMES[k[1]]}")
    return best
