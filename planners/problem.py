"""The planning problem every back-end solves: robot, stance, start and goal states, limits and
options (docs/planning.md)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cached_property
from types import MappingProxyType
from typing import Any, TypeVar

import numpy as np

from .errors import FieldError
from .limits import Limits
from .options import BackendOptions
from .paths import PathKind
from .registry import option_specs
from .robot import Robot
from .stance import Stance

OptionsT = TypeVar("OptionsT", bound=BackendOptions)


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
                raise FieldError((name,), f"must have 3 components, got shape {v.shape}")
            if not np.all(np.isfinite(v)):
                raise FieldError((name,), f"must be finite, got {v.tolist()}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @cached_property  # a state is immutable
    def at_rest(self) -> bool:
        return not any(
            np.any(getattr(self, n)) for n in ("velocity", "acceleration", "omega", "omega_dot")
        )


@dataclass(frozen=True)
class PlanOptions:
    """How to plan: the options every back-end shares, and each back-end's own.

    Attributes:
        path: posture path, ``"euler"`` (linear in Euler angles, the paper) or ``"geodesic"``.
        duration: a fixed transition time T (s); None asks for the minimal one.
        min_duration: a floor on the minimal T (s).
        dt: output sample period (s).
        n_points: the output's number of samples instead (both ends included, ≥ 2): uniform on
            [0, T], strictly increasing, the last exactly at T; None samples at ``dt``.
        on_infeasible: ``"report"`` (a goal out of reach along the path is ``infeasible``) or
            ``"closest"`` (then the plan goes to the farthest feasible pose of the requested
            motion, ``details["reduced_goal"]`` saying so).
        budget_s: compute budget (s); past it the result is ``budget_exceeded``.
        max_samples: cap on the output's samples (decided before sampling).
        sample_output: False: no output samples (the dense verified grid is returned).
        backend: the back-ends' own options by name (each declared once, in its back-end's
            options class; :meth:`of` reads one back-end's, defaults filled in). Every key must
            be declared by a registered back-end, and its value valid there.
    """

    path: PathKind = "euler"
    duration: float | None = None
    min_duration: float = 0.0
    dt: float = 0.01
    n_points: int | None = None
    on_infeasible: str = "report"
    budget_s: float = 10.0
    max_samples: int = 1_000_000
    sample_output: bool = True
    backend: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.path not in ("euler", "geodesic"):
            raise FieldError(
                ("options", "path"), f"must be 'euler' or 'geodesic', got {self.path!r}"
            )
        if self.on_infeasible not in ("report", "closest"):
            raise FieldError(
                ("options", "on_infeasible"),
                f"must be 'report' or 'closest', got {self.on_infeasible!r}",
            )
        for name in ("dt", "budget_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise FieldError(("options", name), f"must be a positive number, got {v!r}")
        if self.n_points is not None and not (
            isinstance(self.n_points, int) and 2 <= self.n_points <= self.max_samples
        ):
            raise FieldError(
                ("options", "n_points"),
                f"must be a whole number of samples from 2 to {self.max_samples}, "
                f"got {self.n_points!r}",
            )
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise FieldError(("options", "duration"), f"must be > 0 s, got {self.duration!r}")
        if not (math.isfinite(self.min_duration) and self.min_duration >= 0):
            raise FieldError(
                ("options", "min_duration"), f"must be >= 0 s, got {self.min_duration!r}"
            )
        specs = option_specs()
        for key, value in self.backend.items():
            if key not in specs:
                raise FieldError(
                    ("options", key),
                    f"no registered back-end has this option; options are {sorted(specs)}",
                )
            specs[key][0].check(value)
        object.__setattr__(self, "backend", MappingProxyType(dict(self.backend)))

    @classmethod
    def create(cls, **values: Any) -> PlanOptions:
        """Shared options by name; any other name is a back-end's option."""
        shared = {f.name for f in fields(cls)} - {"backend"}
        own = {k: v for k, v in values.items() if k not in shared}
        return cls(**{k: v for k, v in values.items() if k in shared}, backend=own)

    def of(self, options: type[OptionsT]) -> OptionsT:
        """One back-end's options (its declared class), defaults where none was given."""
        return options.from_values(self.backend)

    def replace(self, **values: Any) -> PlanOptions:
        """A copy with shared or back-end options changed."""
        shared = {f.name for f in fields(self)} - {"backend"}
        own = {k: v for k, v in values.items() if k not in shared}
        kept = {k: v for k, v in values.items() if k in shared}
        return dataclasses.replace(self, **kept, backend={**self.backend, **own})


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
            options=PlanOptions.create(**options),
        )
