"""API models ↔ core objects. Thin: validation lives in the models and in the core; this maps
core errors to request fields (:class:`RequestError` → 422) and arrays to JSON-safe lists."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from hexapose_client import models as m
from pydantic import ValidationError

from planners import JOINT_NAMES, LEG_NAMES, Robot, Stance, get_preset
from planners.limits import Limits
from planners.planning import (
    BodyState,
    FieldError,
    PlanningProblem,
    PlanOptions,
    SampleCapError,
    option_specs,
    output_sample_count,
)
from planners.servo import servo_for

from .settings import Settings


class RequestError(Exception):
    """A request that is well-formed JSON but invalid for the core; answered with 422."""

    def __init__(self, loc: Sequence[str | int], msg: str, value: Any = None) -> None:
        super().__init__(msg)
        self.errors = [
            {"loc": ["body", *loc], "msg": msg, "type": "value_error", "input": jsonable(value)}
        ]

    @classmethod
    def many(cls, items: Sequence[tuple[Sequence[str | int], str, Any]]) -> RequestError:
        """One error per item (every failing field of an inline robot, not only the first)."""
        first = cls(*items[0])
        for item in items[1:]:
            first.errors.extend(cls(*item).errors)
        return first


class CapExceededError(RequestError):
    """A request over one of the server's caps (grid points, samples, backends)."""


class NotFoundError(Exception):
    """A named resource that does not exist (answered with 404)."""


def resolve_robot(ref: str | dict[str, Any]) -> Robot:
    if isinstance(ref, str):
        try:
            return get_preset(ref)
        except KeyError as e:
            raise RequestError(["robot"], str(e.args[0]), ref) from None
    try:
        return Robot.model_validate(ref)
    except ValidationError as e:
        raise RequestError.many(
            [
                (["robot", *[str(x) for x in err["loc"]]], err["msg"], err.get("input"))
                for err in e.errors()
            ]
        ) from None
    except RecursionError:  # a description nested past what can be validated
        raise RequestError(["robot"], "the robot description is nested too deeply", None) from None


def build_stance(robot: Robot, spec: m.StanceSpec | None, loc: str = "stance") -> Stance:
    spec = spec or m.StanceSpec()
    support = tuple(spec.support) if spec.support is not None else LEG_NAMES
    try:
        stance = Stance.default(robot, support)
        if spec.feet_world:
            extra = sorted(set(spec.feet_world) - set(stance.support))
            if extra:
                raise ValueError(f"feet_world given for legs {extra} that are not in support")
            feet = stance.feet_world.copy()
            for i, leg in enumerate(stance.support):
                if leg in spec.feet_world:
                    feet[i] = spec.feet_world[leg]
            stance = Stance(stance.support, feet)
        if len(stance.hull()) < 3:
            raise ValueError("the support feet are collinear: no support polygon")
    except ValueError as e:
        raise RequestError([loc], str(e), spec.model_dump()) from None
    return stance


def build_limits(robot: Robot, override: m.LimitsOverride | None) -> Limits:
    if override is None:
        return Limits.from_robot(robot)
    kw: dict[str, Any] = {}
    for name in ("velocity", "acceleration", "jerk", "torque"):
        v = getattr(override, name)
        if v is not None:
            kw[name] = np.array([v.coxa, v.femur, v.tibia])
    for name, base in (("q_min", robot.q_min), ("q_max", robot.q_max)):
        per_leg = getattr(override, name)
        if per_leg:
            arr = np.array(base, dtype=float)
            for leg, v in per_leg.items():
                arr[LEG_NAMES.index(leg)] = [v.coxa, v.femur, v.tibia]
            kw[name] = arr
    for name in ("min_stability_margin", "manipulability_floor", "foot_drift_tol", "friction"):
        v = getattr(override, name)
        if v is not None:
            kw[name] = v
    try:
        return Limits.from_robot(robot, **kw)
    except ValueError as e:
        raise RequestError(["limits"], str(e), override.model_dump(exclude_none=True)) from None


def body_state(robot: Robot, pose: m.Pose | m.StartState, loc: str) -> BodyState:
    pos = robot.default_body_position if pose.position is None else np.array(pose.position)
    rates: dict[str, Any] = {}
    if isinstance(pose, m.StartState):
        rates = {
            k: np.array(getattr(pose, k))
            for k in ("velocity", "acceleration", "omega", "omega_dot")
        }
    if abs(math.cos(pose.euler[1])) < 1e-6:
        raise RequestError([loc, "euler"], "pitch at ±90° is an Euler singularity", pose.euler)
    return BodyState(position=pos, euler=np.array(pose.euler), **rates)


def budget(requested: float | None, settings: Settings) -> float:
    b = settings.default_budget_s if requested is None else requested
    if b > settings.max_budget_s:
        msg = f"budget {b} s exceeds the cap max_budget_s = {settings.max_budget_s}"
        raise CapExceededError(["options", "budget_s"], msg, b)
    return b


BYTES_PER_VALUE = 24  # a float in the JSON body, with its separator (at most ~22 characters)


def bytes_per_sample(output: str, n_joints: int) -> int:
    """Response bytes per output sample, an upper estimate: columns carry the time, q, q̇, q̈
    and 6 body vectors; a ROS point carries q, q̇, q̈, effort and its time and keys."""
    columns = (1 + 3 * n_joints + 18) * BYTES_PER_VALUE
    ros = 4 * n_joints * BYTES_PER_VALUE + 150
    servo = (1 + 2 * n_joints) * 8 + 40  # integers of at most 6 digits, and the time
    return {"columns": columns, "ros": ros, "both": columns + ros, "servo": servo}.get(output, 0)


GEOMETRY_OUTLINE_POINTS = 32  # an upper estimate of a body outline's corners


def sample_cap(settings: Settings, output: str, n_joints: int, geometry: bool = False) -> int:
    """Output samples allowed: ``max_samples``, and no more than ``max_response_bytes`` of
    response for the chosen output (and the geometry, if asked for)."""
    per = bytes_per_sample(output, n_joints)
    if geometry and per:  # 4 points and 3 torques a leg, the outline, CoM, margin, time
        per += (5 * n_joints + 3 * GEOMETRY_OUTLINE_POINTS + 5) * BYTES_PER_VALUE
    by_bytes = settings.max_response_bytes // per if per else settings.max_samples
    return max(2, min(settings.max_samples, by_bytes))


def sample_cap_error(e: SampleCapError, settings: Settings | None = None) -> CapExceededError:
    """The one answer to "too many output samples", for fixed and minimal durations alike,
    decided before any sample exists."""
    msg = str(e)
    if settings is not None and e.cap < settings.max_samples:
        msg += (
            f" (max_response_bytes = {settings.max_response_bytes} allows {e.cap} samples of "
            "this output)"
        )
    return CapExceededError(
        ["options", "dt"], msg, {"dt": e.dt, "samples": e.n_samples, "max_samples": e.cap, "T": e.T}
    )


def build_problem(req: m.PlanRequest, settings: Settings, spent: float = 0.0) -> PlanningProblem:
    """The core's problem of a request; ``spent`` seconds of its budget are already gone (its
    wait in the queue), so the core gets what is left."""
    robot = resolve_robot(req.robot)
    o = req.options
    sample_output = req.output != "none"
    stance = build_stance(robot, req.stance)
    if req.output == "servo":
        missing = [
            f"{leg}.{j}"
            for leg in stance.support
            for j in JOINT_NAMES
            if servo_for(robot.servos, f"{leg}.{j}") is None
        ]
        if missing:
            raise RequestError(
                ["output"],
                f"output 'servo' needs a servo model (robot.servos) for every support joint; "
                f"none for {', '.join(missing)}",
                "servo",
            )
    if req.geometry and req.output == "none":
        raise RequestError(
            ["geometry"],
            "the geometry is drawn at the output's samples: choose an output other than 'none'",
            True,
        )
    cap = sample_cap(settings, req.output, 3 * stance.n, req.geometry)
    if o.duration is not None and sample_output and o.n_points is None:  # n_points: checked
        n = output_sample_count(o.duration, o.dt)  # against the cap by PlanOptions
        if n > cap:
            raise sample_cap_error(SampleCapError(n, cap, o.duration, o.dt), settings)
    values = o.model_dump()
    declared = option_specs()  # every back-end's own options, each declared once
    try:
        options = PlanOptions(
            path=o.path,
            duration=o.duration,
            min_duration=o.min_duration,
            dt=o.dt,
            n_points=o.n_points,
            on_infeasible=o.on_infeasible,
            budget_s=max(budget(o.budget_s, settings) - spent, 1e-6),
            max_samples=cap,
            sample_output=sample_output,
            backend={k: v for k, v in values.items() if k in declared},
        )
    except FieldError as e:
        raise RequestError(list(e.loc), e.msg, values.get(e.loc[-1])) from None
    return PlanningProblem(
        robot=robot,
        stance=stance,
        start=body_state(robot, req.start, "start"),
        goal=body_state(robot, req.goal, "goal"),
        limits=build_limits(robot, req.limits),
        options=options,
    )


def clean_errors(errors: Any) -> list[dict[str, Any]]:
    """Validation errors without the exception objects pydantic may put in ``ctx``."""
    out = []
    for e in errors:
        e = dict(e)
        if "ctx" in e:
            e["ctx"] = {k: str(v) for k, v in e["ctx"].items()}
        e.pop("url", None)
        out.append(e)
    return out


# ---- core → API ------------------------------------------------------------------------------


_PLAIN = frozenset({str, int, bool, type(None)})


def jsonable(x: Any) -> Any:
    """numpy and non-finite floats → JSON-safe values (NaN/±Inf → None)."""
    kind = type(x)  # the leaves first: a plan's details are mostly plain floats
    if kind is float:
        return x if math.isfinite(x) else None
    if kind in _PLAIN:
        return x
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, bytes | bytearray):
        text = bytes(x[:500]).decode("utf-8", errors="replace")
        return text + ("…" if len(x) > 500 else "")
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def joint_values(v: Sequence[float]) -> m.JointValues:
    return m.JointValues(**dict(zip(JOINT_NAMES, (float(x) for x in v), strict=True)))
