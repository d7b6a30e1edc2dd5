"""A sweep's specification: robots (with parameter ranges), stances, goals, back-ends and what to
compute per item; validated by pydantic like the API's models (YAML or JSON files)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..errors import FieldError

LegName = Literal["RF", "RM", "RR", "LR", "LM", "LF"]
PARAMETERS = ("coxa", "femur", "tibia", "hip_spacing", "body_height", "mass")


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, populate_by_name=True)


class Range(_Spec):
    """``num`` values evenly spaced from ``min`` to ``max`` (both included)."""

    min: float
    max: float
    num: int = Field(ge=1, le=1000)

    def values(self) -> list[float]:
        return [float(v) for v in np.linspace(self.min, self.max, self.num)]


class RobotSpec(_Spec):
    """A preset or a robot file, optionally varied: link lengths ``coxa``, ``femur``, ``tibia``
    (m), ``hip_spacing`` (a factor on every hip's distance from the body centre; the feet move
    with their hips), ``body_height`` (m) and ``mass`` (kg; the inertia scales with it). Every
    combination of the values is one robot."""

    preset: str | None = "phantomx"
    file: str | None = None
    vary: dict[Literal[PARAMETERS], list[float] | Range] = Field(default_factory=dict)  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _one_source(self) -> RobotSpec:
        if self.file is not None:
            self.preset = None
        if self.preset is None and self.file is None:
            raise FieldError(("robots",), "give a preset or a file")
        return self


class GoalGrid(_Spec):
    yaw: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))
    pitch: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))
    roll: Range = Field(default_factory=lambda: Range(min=0.0, max=0.0, num=1))


class GoalRandom(_Spec):
    n: int = Field(ge=1, le=1_000_000)
    seed: int = 0
    max_angle: float = Field(0.1, gt=0, le=1.0, description="|ψ|, |θ|, |φ| ≤ this, rad")


class GoalSpec(_Spec):
    """Goal postures (ψ, θ, φ) in radians: a grid, random samples with a seed, a file (CSV rows
    or a JSON/YAML list of triples) or a list, or several of them together."""

    grid: GoalGrid | None = None
    random: GoalRandom | None = None
    file: str | None = None
    given: list[Annotated[list[float], Field(min_length=3, max_length=3)]] | None = Field(
        None, alias="list", description="(ψ, θ, φ) triples"
    )

    def postures(self) -> list[tuple[float, float, float]]:
        out: list[tuple[float, float, float]] = []
        if self.grid is not None:
            g = self.grid
            out += [
                (y, p, r) for y in g.yaw.values() for p in g.pitch.values() for r in g.roll.values()
            ]
        if self.random is not None:
            rng = np.random.default_rng(self.random.seed)
            e = rng.uniform(-self.random.max_angle, self.random.max_angle, (self.random.n, 3))
            out += [tuple(map(float, row)) for row in e]  # type: ignore[misc]
        if self.file is not None:
            out += _read_postures(Path(self.file))
        if self.given is not None:
            out += [tuple(map(float, row)) for row in self.given]  # type: ignore[misc]
        return out


class WorkspaceSpec(_Spec):
    """The θ–φ slice whose feasible area a ``workspace`` item measures (rad)."""

    range: float = Field(0.4, gt=0, le=1.5)
    num: int = Field(41, ge=3, le=401)


class RangesSpec(_Spec):
    """How far each body axis is searched from the standing pose, both ways."""

    angle: float = Field(0.6, gt=0, le=1.5, description="ψ, θ, φ, rad")
    shift: float = Field(0.1, gt=0, le=1.0, description="x, y, z, m")


class SweepSpec(_Spec):
    """What to sweep. Items: every robot variant × stance × goal × back-end for ``plan``, every
    robot variant × stance for ``workspace`` and for ``ranges``."""

    robots: list[RobotSpec] = Field(default_factory=lambda: [RobotSpec()], min_length=1)
    stances: list[list[LegName] | None] = Field([None], min_length=1)
    goals: GoalSpec = Field(default_factory=lambda: GoalSpec(given=[[0.0, 0.0, 0.0]]))
    backends: list[str] = Field(default_factory=lambda: ["quintic"], min_length=1)
    options: dict[str, Any] = Field(default_factory=dict, description="plan options by name")
    compute: list[Literal["plan", "workspace", "ranges"]] = Field(["plan"], min_length=1)
    workspace: WorkspaceSpec = Field(default_factory=WorkspaceSpec)
    ranges: RangesSpec = Field(default_factory=RangesSpec)
    batch_size: int = Field(64, ge=1, le=100_000, description="items per task")

    @classmethod
    def load(cls, path: str | Path) -> SweepSpec:
        text = Path(path).read_text()
        data = yaml.safe_load(text) if str(path).endswith((".yaml", ".yml")) else None
        return cls.model_validate(data if data is not None else yaml.safe_load(text))


def _read_postures(path: Path) -> list[tuple[float, float, float]]:
    if path.suffix.lower() == ".csv":
        rows = np.loadtxt(path, delimiter=",", ndmin=2)
    else:
        rows = np.asarray(yaml.safe_load(path.read_text()), dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 3:
        raise FieldError(("goals", "file"), f"{path}: rows of three angles (ψ, θ, φ) expected")
    return [tuple(map(float, r)) for r in rows]  # type: ignore[misc]
