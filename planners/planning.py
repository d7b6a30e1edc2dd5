"""The planning interface shared by every back-end (docs/planning.md).

A :class:`PlanningProblem` goes in; a :class:`PlanResult` comes out of :func:`plan`, whichever
back-end made it. :func:`plan` times the back-end, then runs the shared verifier on its
trajectory; the verifier has the last word (a back-end that says "ok" about a trajectory that
fails a check gets status ``infeasible``).

Verification resolution: a back-end hands over its trajectory as a function of time
(:attr:`BackendOutput.motion`) and its duration T. The verifier checks it on a dense uniform
grid of its own (:func:`verification_grid`: at least 200 intervals and at most 1 ms apart, up
to 20,000 intervals), so the verdict never depends on the requested output period; the output
samples are then exact samples of the same function at the requested ``dt``. Their number is
known from T and dt before anything is sampled: over ``max_samples`` :func:`plan` raises
:class:`SampleCapError` (the service answers 422 naming ``options.dt``).

Back-ends are small classes behind the :class:`Backend` protocol, registered by name. Built-in
ones are registered as import paths so that heavy dependencies load only when used.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from .errors import FieldError, HexaposeError, SampleCapError, UnknownNameError
from .problem import BodyState, PlanningProblem, PlanOptions
from .registry import (
    BackendInfo,
    Registered,
    backend_names,
    list_backends,
    option_specs,
    register,
    unregister,
    warm_up_backends,
    warm_up_part,
    warm_up_parts,
)
from .registry import get_backend as registry_get
from .report import limit_scales
from .trajectory import Trajectory
from .verify import FeasibilityReport, verify

__all__ = [
    "MAX_T",
    "Backend",
    "BackendInfo",
    "BackendOutput",
    "BodyState",
    "FieldError",
    "HexaposeError",
    "PlanOptions",
    "PlanResult",
    "PlanningProblem",
    "SampleCapError",
    "Status",
    "UnknownNameError",
    "backend_names",
    "get_backend",
    "list_backends",
    "option_specs",
    "output_grid",
    "output_sample_count",
    "plan",
    "register",
    "unregister",
    "verification_grid",
    "verified",
    "warm_up_backends",
    "warm_up_part",
    "warm_up_parts",
]


class Status(StrEnum):
    OK = "ok"  # a trajectory that passes every check
    INFEASIBLE = "infeasible"  # no trajectory of this kind meets the request; the report says why
    LIMITS_TOO_TIGHT = "limits_too_tight"  # no duration satisfies the limits (e.g. torque at rest)
    BUDGET_EXCEEDED = "budget_exceeded"  # the compute budget ran out first
    SOLVER_FAILED = "solver_failed"  # a numerical solver gave up


class Backend(Registered, Protocol):
    """A planning back-end: an ``info`` (what it supports), its ``options`` class and ``solve``.
    It may also define ``warm_up(self) -> None`` (its lazy imports, run once per worker process
    at start) and a longer warm-up in parts, ``warm_up_parts(self) -> int`` and
    ``warm_up_part(self, i)`` (run after it, one job a part: :func:`warm_up_parts`)."""

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        """Plan; ``deadline`` is a ``time.perf_counter()`` value past which to give up."""
        ...


def get_backend(name: str) -> Backend:
    """The registered back-end ``name`` (:class:`UnknownNameError` naming ``backend`` if none)."""
    impl: Backend = registry_get(name)  # type: ignore[assignment]
    return impl


Motion = Callable[[np.ndarray], Trajectory]  # times (n,) in [0, T] → exact samples there
# (the verifier's samples of an output's motion, their report, the deadline) → the back-end's
# next output, or None to let this one stand (:func:`verified`)
Refine = Callable[[Trajectory, FeasibilityReport, float], "BackendOutput | None"]


@dataclass(frozen=True)
class BackendOutput:
    """What a back-end hands back to :func:`plan` before verification.

    A planned trajectory comes as ``motion`` (a function of time, sampled exactly wherever it is
    asked) with its ``duration``; :func:`plan` verifies it densely and samples the output.
    ``trajectory`` is for back-ends whose output only exists as samples (the baselines' jumps):
    it is verified as given.

    ``refine``: a back-end that tunes its answer to the verifier's findings (its limits hold at
    its own stages, and between them only as far as the dense check shows) hands :func:`plan`
    its output with ``refine`` and takes the report in place of a dense check of its own; each
    next output it returns is verified in turn (docs/planning.md, "Refinement")."""

    status: Status
    trajectory: Trajectory | None = None
    message: str = ""
    details: dict[str, Any] = field(default_factory=dict)
    motion: Motion | None = None
    duration: float | None = None
    n_breaks: int = 0  # acceleration steps of a piecewise-smooth motion (sets the grid)
    refine: Refine | None = field(default=None, repr=False, compare=False)


VERIFY_MIN_INTERVALS = 200
VERIFY_MAX_PERIOD = 1e-3  # s
VERIFY_MAX_INTERVALS = 20_000
VERIFY_PER_SEGMENT = 4  # samples per smooth piece of a piecewise-smooth motion


MAX_T = 3600.0  # s: the longest transition planned (as the API's longest fixed duration)


def verification_grid(T: float, n_breaks: int = 0) -> np.ndarray:
    """The verifier's uniform grid on [0, T]: ≥ 200 intervals, ≤ 1 ms apart, ≥ 4 per smooth
    piece when the motion has ``n_breaks`` acceleration steps, and ≤ 20,000 intervals (past
    20 s the period grows; such slow motions are smooth on that scale). Any finite T ≥ 0."""
    per_period = min(T / VERIFY_MAX_PERIOD, float(VERIFY_MAX_INTERVALS))  # no overflow
    n = max(math.ceil(per_period - 1e-9), VERIFY_MIN_INTERVALS, VERIFY_PER_SEGMENT * (n_breaks + 1))
    return np.linspace(0.0, T, min(n, VERIFY_MAX_INTERVALS) + 1)


def output_sample_count(T: float, dt: float, n_points: int | None = None) -> int:
    """Samples of :func:`output_grid` (both ends included), computed without allocating (any
    finite T; past 1e15 samples the count is capped there, far over every cap)."""
    if n_points is not None:
        return n_points
    if not T / dt < 1e15:
        return 10**15
    return max(1, math.ceil(T / dt - 1e-9)) + 1


def output_grid(T: float, dt: float, n_points: int | None = None) -> np.ndarray:
    """Uniform samples on [0, T] with period ≤ dt (or ``n_points`` of them), both ends included:
    strictly increasing for T > 0, the last exactly T."""
    return np.linspace(0.0, T, output_sample_count(T, dt, n_points))


@dataclass(frozen=True)
class PlanResult:
    backend: str
    status: Status
    message: str
    trajectory: Trajectory | None
    report: FeasibilityReport | None
    details: dict[str, Any]
    compute_time: float  # s, back-end plus verification
    motion: Motion | None = field(default=None, repr=False, compare=False)
    duration: float | None = None
    # seconds by stage: "backend", "verification", "output" (sampling the answer)
    timings: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    def state_at(self, t: float) -> BodyState:
        """The body's full state at time ``t`` of the plan (exact: the planned motion itself, not
        an interpolation of samples), in the form a new problem's ``start`` takes: pose, ṗ, p̈,
        world ω and ω̇. Past the end the goal is held at rest."""
        if self.motion is None or self.duration is None:
            raise FieldError(
                ("t",),
                f"{self.backend}: this result has no planned motion to "
                f"sample (status {self.status.value})",
            )
        if not math.isfinite(t) or t < 0:
            raise FieldError(("t",), f"must be a time >= 0 s, got {t!r}")
        s = self.motion(np.array([min(float(t), self.duration)]))
        if t >= self.duration:
            return BodyState(position=s.position[0], euler=s.euler[0])
        return BodyState(
            position=s.position[0],
            euler=s.euler[0],
            velocity=s.velocity[0],
            acceleration=s.acceleration[0],
            omega=s.omega[0],
            omega_dot=s.omega_dot[0],
        )


def plan(problem: PlanningProblem, backend: str = "quintic") -> PlanResult:
    """Plan with the named back-end and verify the result with the shared verifier; with
    ``options.on_infeasible = "closest"`` a goal out of reach along the path is replaced by the
    farthest feasible pose of the requested motion (:func:`_closest`)."""
    res = _plan(problem, backend)
    if problem.options.on_infeasible == "closest" and res.status == Status.INFEASIBLE:
        return _closest(problem, backend, res) or res
    return res


def _closest(problem: PlanningProblem, backend: str, res: PlanResult) -> PlanResult | None:
    """The plan to the closest feasible goal along the request's straight path (the back-end's
    ``details.violation.closest``: σ* − 1e-4), or None where there is none or it fails too."""
    violation = res.details.get("violation") or {}
    closest = violation.get("closest")
    left = problem.options.budget_s - res.compute_time
    if not closest or left <= 0:
        return None
    goal = BodyState(position=np.asarray(closest["position"]), euler=np.asarray(closest["euler"]))
    opts = problem.options.replace(on_infeasible="report", budget_s=left)
    again = _plan(replace(problem, goal=goal, options=opts), backend)
    if not again.ok:
        return None
    stopped = {k: violation.get(k) for k in ("constraint", "leg", "joint", "fraction", "values")}
    details = {**again.details, "reduced_goal": {**closest, "stopped_by": stopped}}
    why = "; ".join(violation.get("values") or []) or str(violation.get("constraint"))
    message = (
        f"the goal is out of reach along the path ({why}); planned to the closest feasible "
        f"pose, σ = {closest['fraction']:.4f} of the requested motion"
    )
    compute = res.compute_time + again.compute_time
    return replace(again, message=message, details=details, compute_time=compute)


def _plan(problem: PlanningProblem, backend: str) -> PlanResult:
    impl = get_backend(backend)
    info = impl.info
    unfit = why_unfit(problem, info)
    if unfit is not None:
        raise FieldError(*unfit)
    opt = problem.options
    t0 = time.perf_counter()
    out = impl.solve(problem, t0 + opt.budget_s)
    timings = {"backend": time.perf_counter() - t0, "verification": 0.0, "output": 0.0}
    out, dense, report = verified(problem, out, t0 + opt.budget_s, timings)
    status, message, details, traj = out.status, out.message, dict(out.details), out.trajectory
    if dense is not None and out.motion is not None and out.duration is not None:
        t2 = time.perf_counter()
        if opt.sample_output:
            t_out = output_grid(out.duration, opt.dt, opt.n_points)
            # the same grid (e.g. 1 kHz output of a motion over 0.2 s): the verified samples
            # are the output, so they are mapped once
            same = len(t_out) == dense.n and np.array_equal(t_out, dense.t)
            traj = dense if same else out.motion(t_out)
            details["dt"] = float(t_out[1] - t_out[0]) if len(t_out) > 1 else 0.0
            details["n_points"] = len(t_out)
        else:
            traj = dense
        timings["output"] = time.perf_counter() - t2
        details["verified_on"] = {
            "grid": "dense",
            "samples": dense.n,
            "period_s": dense.duration / (dense.n - 1),
        }
    elif traj is not None:
        t1 = time.perf_counter()
        report = verify(problem.robot, problem.stance, traj, problem.limits)
        timings["verification"] = time.perf_counter() - t1
        details["verified_on"] = {"grid": "output", "samples": traj.n}  # a baseline's samples
    if report is not None and opt.duration is not None and not report.feasible:
        message = limit_scales(report, opt.duration, details, message)
    if report is not None and status == Status.OK and not report.feasible:
        status = Status.INFEASIBLE
        message = (message + "; " if message else "") + report.summary()
    elapsed = time.perf_counter() - t0
    if status == Status.OK and elapsed > opt.budget_s:
        status, message = (
            Status.BUDGET_EXCEEDED,
            f"took {elapsed:.3f} s of a {opt.budget_s:g} s budget",
        )
    if status == Status.BUDGET_EXCEEDED:  # no half-checked trajectory leaves a spent budget
        traj = None
    return PlanResult(
        info.name,
        status,
        message,
        traj,
        report,
        details,
        elapsed,
        out.motion,
        out.duration,
        timings,
    )


def verified(
    problem: PlanningProblem,
    out: BackendOutput,
    deadline: float,
    timings: dict[str, float] | None = None,
) -> tuple[BackendOutput, Trajectory | None, FeasibilityReport | None]:
    """A back-end's output, its motion sampled on the verifier's grid, and their report; while
    the output has a ``refine``, the back-end answers the report with its next output (verified
    in turn) or lets it stand. No motion: (the output, None, None). ``timings`` gets the seconds
    of verification and refinement added to ``"verification"`` and ``"backend"``. Raises
    :class:`SampleCapError` for an output past ``options.max_samples``, before sampling it."""
    clock = {} if timings is None else timings
    while out.motion is not None:
        T = out.duration
        if T is None:
            raise TypeError("a back-end gave a motion without its duration")
        if not (math.isfinite(T) and T <= MAX_T):  # no duration a servo follows helps
            return _too_long(T, out.details), None, None
        opt = problem.options
        if opt.sample_output:  # decided before anything of that size exists
            n_out = output_sample_count(T, opt.dt, opt.n_points)
            if n_out > opt.max_samples:
                raise SampleCapError(n_out, opt.max_samples, T, opt.dt)
        t1 = time.perf_counter()
        dense = out.motion(verification_grid(T, out.n_breaks))
        report = verify(problem.robot, problem.stance, dense, problem.limits)
        t2 = time.perf_counter()
        clock["verification"] = clock.get("verification", 0.0) + t2 - t1
        if out.refine is None:
            return out, dense, report
        again = out.refine(dense, report, deadline)
        clock["backend"] = clock.get("backend", 0.0) + time.perf_counter() - t2
        if again is None:
            return out, dense, report
        out = again
    return out, None, None


def why_unfit(problem: PlanningProblem, info: BackendInfo) -> tuple[tuple[str, ...], str] | None:
    """Why a back-end cannot take this request (its path kind, a moving start) as the field and
    the reason, or None: :func:`plan` refuses it, ``auto`` leaves the back-end out."""
    if problem.options.path not in info.paths:
        why = (
            f"backend {info.name!r} supports paths {list(info.paths)}, not {problem.options.path!r}"
        )
        return ("options", "path"), why
    if not problem.start.at_rest and not info.moving_start:
        movers = [b.name for b in list_backends() if b.moving_start]
        why = (
            f"backend {info.name!r} needs a start at rest (start rates must be "
            f"zero); back-ends that start moving: {', '.join(movers)}"
        )
        return ("start",), why
    return None


def _too_long(T: float, details: dict[str, Any]) -> BackendOutput:
    """A plan longer than :data:`MAX_T`: the limits are too tight for this motion."""
    msg = (
        f"the plan would take {T:.4g} s, past the longest transition planned ({MAX_T:g} s): "
        "the limits are too tight for this motion"
    )
    details = {**details, "T": T if math.isfinite(T) else None, "max_T": MAX_T}
    return BackendOutput(Status.LIMITS_TOO_TIGHT, None, msg, details)
