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

import importlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, ClassVar, Protocol

import numpy as np

from .limits import Limits
from .paths import PathKind
from .robot import Robot
from .stance import Stance
from .trajectory import Trajectory
from .verify import FeasibilityReport, verify


class Status(StrEnum):
    OK = "ok"  # a trajectory that passes every check
    INFEASIBLE = "infeasible"  # no trajectory of this kind meets the request; the report says why
    LIMITS_TOO_TIGHT = "limits_too_tight"  # no duration satisfies the limits (e.g. torque at rest)
    BUDGET_EXCEEDED = "budget_exceeded"  # the compute budget ran out first
    SOLVER_FAILED = "solver_failed"  # a numerical solver gave up


@dataclass(frozen=True)
class BodyState:
    """Body pose and (optionally) its rates, world frame: position p (m), Euler E (rad),
    velocity ṗ, acceleration p̈, angular velocity ω and acceleration ω̇. Vectors ``(3,)``."""

    position: np.ndarray
    euler: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega_dot: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name in ("position", "euler", "velocity", "acceleration", "omega", "omega_dot"):
            v = np.array(getattr(self, name), dtype=float)
            if v.shape != (3,):
                raise ValueError(f"{name} must have 3 components, got shape {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite, got {v.tolist()}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def at_rest(self) -> bool:
        return not any(
            np.any(getattr(self, n)) for n in ("velocity", "acceleration", "omega", "omega_dot")
        )


@dataclass(frozen=True)
class PlanOptions:
    """How to plan.

    Attributes:
        path: posture path, ``"euler"`` (linear in Euler angles, the paper) or ``"geodesic"``.
        duration: a fixed transition time T (s); None asks for the minimal one.
        min_duration: a floor on the minimal T (s).
        dt: output sample period (s).
        budget_s: compute budget (s); past it the result is ``budget_exceeded``.
        t_search: how the quintic finds the minimal T: ``"closed_form"`` (time-scaling law) or
            ``"iterative"`` (the paper: increase T by ``iterative_step`` until the check passes).
        iterative_step: step of the iterative search (s).
    """

    path: PathKind = "euler"
    duration: float | None = None
    min_duration: float = 0.0
    dt: float = 0.01
    budget_s: float = 10.0
    t_search: str = "closed_form"
    iterative_step: float = 0.01
    max_samples: int = 1_000_000
    sample_output: bool = True  # False: no output samples (the dense verified grid is returned)
    gridpoints: int | None = None  # toppra: stages of the path discretisation (None: its rule)
    objective: str = "min_jerk"  # optimal: min_jerk, min_energy or min_time
    nodes: int = 40  # optimal: collocation nodes minus one (intervals of constant jerk)
    follow_path: bool = False  # optimal: keep the body on the straight path (time law only)

    def __post_init__(self) -> None:
        if self.path not in ("euler", "geodesic"):
            raise ValueError(f"options.path must be 'euler' or 'geodesic', got {self.path!r}")
        if self.t_search not in ("closed_form", "iterative"):
            raise ValueError(
                f"options.t_search must be closed_form or iterative: {self.t_search!r}"
            )
        for name in ("dt", "budget_s", "iterative_step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"options.{name} must be a positive number, got {v!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"options.duration must be > 0 s, got {self.duration!r}")
        if not (math.isfinite(self.min_duration) and self.min_duration >= 0):
            raise ValueError(f"options.min_duration must be >= 0 s, got {self.min_duration!r}")
        if self.objective not in ("min_jerk", "min_energy", "min_time"):
            raise ValueError(f"options.objective must be min_jerk, min_energy or min_time, got "
                             f"{self.objective!r}")  # fmt: skip
        if not 4 <= self.nodes <= 400:
            raise ValueError(f"options.nodes must be in 4..400, got {self.nodes!r}")
        if self.gridpoints is not None and not 10 <= self.gridpoints <= 5000:
            raise ValueError(f"options.gridpoints must be in 10..5000, got {self.gridpoints!r}")


@dataclass(frozen=True)
class PlanningProblem:
    robot: Robot
    stance: Stance
    start: BodyState
    goal: BodyState
    limits: Limits
    options: PlanOptions = field(default_factory=PlanOptions)

    @classmethod
    def create(
        cls,
        robot: Robot,
        goal_euler: Any,
        *,
        goal_position: Any = None,
        stance: Stance | None = None,
        start: BodyState | None = None,
        limits: Limits | None = None,
        **options: Any,
    ) -> PlanningProblem:
        """Convenience: defaults are the robot's standing stance, level start, robot limits."""
        p0 = robot.default_body_position
        goal = BodyState(
            position=p0 if goal_position is None else np.asarray(goal_position, float),
            euler=np.asarray(goal_euler, float),
        )
        return cls(
            robot=robot,
            stance=stance or Stance.default(robot),
            start=start or BodyState(position=p0, euler=np.zeros(3)),
            goal=goal,
            limits=limits or Limits.from_robot(robot),
            options=PlanOptions(**options),
        )


Motion = Callable[[np.ndarray], Trajectory]  # times (n,) in [0, T] → exact samples there


@dataclass(frozen=True)
class BackendOutput:
    """What a back-end hands back to :func:`plan` before verification.

    A planned trajectory comes as ``motion`` (a function of time, sampled exactly wherever it is
    asked) with its ``duration``; :func:`plan` verifies it densely and samples the output.
    ``trajectory`` is for back-ends whose output only exists as samples (the baselines' jumps):
    it is verified as given."""

    status: Status
    trajectory: Trajectory | None = None
    message: str = ""
    details: dict[str, Any] = field(default_factory=dict)
    motion: Motion | None = None
    duration: float | None = None
    n_breaks: int = 0  # acceleration steps of a piecewise-smooth motion (sets the grid)


class FieldError(ValueError):
    """Malformed for this request: ``loc`` names the field (e.g. ``("limits", "jerk")``)."""

    def __init__(self, loc: tuple[str, ...], msg: str) -> None:
        super().__init__(f"{'.'.join(loc)}: {msg}")
        self.loc, self.msg = loc, msg


class SampleCapError(ValueError):
    """The requested output needs more samples than allowed (decided before sampling)."""

    def __init__(self, n_samples: int, cap: int, T: float, dt: float) -> None:
        super().__init__(
            f"options.dt: a plan of T = {T:.4g} s at dt = {dt:g} s has {n_samples} samples, over "
            f"the cap of {cap}; use a larger dt, or output 'none' for the report alone"
        )
        self.n_samples, self.cap, self.T, self.dt = n_samples, cap, T, dt


VERIFY_MIN_INTERVALS = 200
VERIFY_MAX_PERIOD = 1e-3  # s
VERIFY_MAX_INTERVALS = 20_000
VERIFY_PER_SEGMENT = 4  # samples per smooth piece of a piecewise-smooth motion


def verification_grid(T: float, n_breaks: int = 0) -> np.ndarray:
    """The verifier's uniform grid on [0, T]: ≥ 200 intervals, ≤ 1 ms apart, ≥ 4 per smooth
    piece when the motion has ``n_breaks`` acceleration steps, and ≤ 20,000 intervals (past
    20 s the period grows; such slow motions are smooth on that scale)."""
    n = math.ceil(T / VERIFY_MAX_PERIOD - 1e-9)
    n = max(n, VERIFY_MIN_INTERVALS, VERIFY_PER_SEGMENT * (n_breaks + 1))
    return np.linspace(0.0, T, min(n, VERIFY_MAX_INTERVALS) + 1)


def output_sample_count(T: float, dt: float) -> int:
    """Samples of :func:`output_grid` (both ends included), computed without allocating."""
    return max(1, math.ceil(T / dt - 1e-9)) + 1


def output_grid(T: float, dt: float) -> np.ndarray:
    """Uniform samples on [0, T] with period ≤ dt and both ends included."""
    return np.linspace(0.0, T, output_sample_count(T, dt))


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

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    def state_at(self, t: float) -> BodyState:
        """The body's full state at time ``t`` of the plan (exact: the planned motion itself, not
        an interpolation of samples), in the form a new problem's ``start`` takes: pose, ṗ, p̈,
        world ω and ω̇. Past the end the goal is held at rest."""
        if self.motion is None or self.duration is None:
            raise ValueError(f"{self.backend}: this result has no planned motion to sample "
                             f"(status {self.status.value})")  # fmt: skip
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"t must be a time >= 0 s, got {t!r}")
        s = self.motion(np.array([min(float(t), self.duration)]))
        if t >= self.duration:
            return BodyState(position=s.position[0], euler=s.euler[0])
        return BodyState(
            position=s.position[0], euler=s.euler[0], velocity=s.velocity[0],
            acceleration=s.acceleration[0], omega=s.omega[0], omega_dot=s.omega_dot[0],
        )  # fmt: skip


@dataclass(frozen=True)
class BackendInfo:
    name: str
    summary: str
    baseline: bool = False
    fixed_duration: bool = True
    minimal_duration: bool = True
    moving_start: bool = False
    paths: tuple[str, ...] = ("euler", "geodesic")
    jerk_limits: bool = True  # honours a joint jerk limit (else a request with one is refused)


class Backend(Protocol):
    info: ClassVar[BackendInfo]

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        """Plan; ``deadline`` is a ``time.perf_counter()`` value past which to give up."""
        ...


_REGISTRY: dict[str, str | Callable[[], Backend]] = {
    "quintic": "planners.backends.quintic:QuinticBackend",
    "toppra": "planners.backends.toppra:ToppraBackend",
    "ruckig": "planners.backends.ruckig:RuckigBackend",
    "optimal": "planners.backends.optimal:OptimalBackend",
    "step": "planners.backends.baselines:StepBackend",
    "linear": "planners.backends.baselines:LinearBackend",
}


def register(name: str, factory: str | Callable[[], Backend]) -> None:
    """Register a back-end under ``name``: a ``"module:Class"`` path or a factory."""
    _REGISTRY[name] = factory


def backend_names() -> list[str]:
    return sorted(_REGISTRY)


def get_backend(name: str) -> Backend:
    try:
        entry = _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown backend {name!r}; backends are {backend_names()}") from None
    if isinstance(entry, str):
        module, _, attr = entry.partition(":")
        factory: Callable[[], Backend] = getattr(importlib.import_module(module), attr)
    else:
        factory = entry
    return factory()


def list_backends() -> list[BackendInfo]:
    """What each registered back-end supports."""
    return [get_backend(n).info for n in backend_names()]


def plan(problem: PlanningProblem, backend: str = "quintic") -> PlanResult:
    """Plan with the named back-end and verify the result with the shared verifier."""
    impl = get_backend(backend)
    info = impl.info
    if problem.options.path not in info.paths:
        raise FieldError(("options", "path"), f"backend {backend!r} supports paths "
                         f"{list(info.paths)}, not {problem.options.path!r}")  # fmt: skip
    if not problem.start.at_rest and not info.moving_start:
        movers = [b.name for b in list_backends() if b.moving_start]
        raise FieldError(
            ("start",), f"backend {backend!r} needs a start at rest (start rates must be "
            f"zero); back-ends that start moving: {', '.join(movers)}",
        )  # fmt: skip
    opt = problem.options
    t0 = time.perf_counter()
    out = impl.solve(problem, t0 + opt.budget_s)
    report = None
    status = out.status
    message = out.message
    details = dict(out.details)
    traj = out.trajectory
    if out.motion is not None:
        assert out.duration is not None, f"backend {backend!r} gave a motion without its duration"
        T = out.duration
        if opt.sample_output:  # decided before anything of that size exists
            n_out = output_sample_count(T, opt.dt)
            if n_out > opt.max_samples:
                raise SampleCapError(n_out, opt.max_samples, T, opt.dt)
        dense = out.motion(verification_grid(T, out.n_breaks))
        report = verify(problem.robot, problem.stance, dense, problem.limits)
        if opt.sample_output:
            t_out = output_grid(T, opt.dt)
            traj = out.motion(t_out)
            details["dt"] = float(t_out[1] - t_out[0]) if len(t_out) > 1 else 0.0
        else:
            traj = dense
        details["verified_on"] = {"grid": "dense", "samples": dense.n,
                                  "period_s": dense.duration / (dense.n - 1)}  # fmt: skip
    elif traj is not None:
        report = verify(problem.robot, problem.stance, traj, problem.limits)
        details["verified_on"] = {"grid": "output", "samples": traj.n}  # a baseline's samples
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
        info.name, status, message, traj, report, details, elapsed, out.motion, out.duration
    )
