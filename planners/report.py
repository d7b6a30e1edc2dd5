"""The verifier's vocabulary: check names, outcomes, worst cases and the report (docs/verifier.md).

Shared by the verifier, the back-ends (which read reports to tighten their limits), the service
and the CLI, so a check is named the same way everywhere.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal, TypeVar

import numpy as np

from . import engines
from .errors import UnknownNameError
from .robot import JOINT_NAMES

_T = TypeVar("_T")


class Check(StrEnum):
    """The verifier's checks, in report order (a member equals its string name)."""

    REACHABILITY = "reachability"
    JOINT_POSITION = "joint_position"
    SERVO_RANGE = "servo_range"
    JOINT_VELOCITY = "joint_velocity"
    JOINT_ACCELERATION = "joint_acceleration"
    JOINT_JERK = "joint_jerk"
    JOINT_TORQUE = "joint_torque"
    TORQUE_SPEED = "torque_speed"
    SINGULARITY = "singularity"
    STABILITY = "stability"
    FOOT_DRIFT = "foot_drift"
    CONSISTENCY = "consistency"
    FORCE_BALANCE = "force_balance"
    FRICTION_CONE = "friction_cone"


CHECKS: tuple[Check, ...] = tuple(Check)
# checks of joint rates and torques: what a longer duration (or a slower time law) relieves
RATE_CHECKS: tuple[Check, ...] = (
    Check.JOINT_VELOCITY,
    Check.JOINT_ACCELERATION,
    Check.JOINT_JERK,
    Check.JOINT_TORQUE,
    Check.TORQUE_SPEED,
)
TORQUE_MODELS = {
    "min_norm": "Newton–Euler wrench, minimum-norm foot forces",
    "foot_forces": "Newton–Euler wrench, the plan's foot forces",
}
CheckOutcome = Literal["passed", "failed", "skipped"]


@dataclass(frozen=True)
class WorstCase:
    """Where a check is closest to (or furthest past) its limit.

    ``margin`` is the slack (limit side minus value; negative = violated) and ``ratio`` how much of
    the limit is used (> 1 = violated); for two-sided position limits, the ratio is the distance
    from the range's centre over its half width.
    """

    time: float
    sample: int
    value: float
    limit: float
    margin: float
    ratio: float
    leg: str | None = None
    joint: str | None = None  # full name, e.g. "RF.femur"


@dataclass(frozen=True)
class CheckResult:
    name: Check
    status: CheckOutcome
    worst: WorstCase | None = None
    n_failed: int = 0  # samples with at least one failure
    n_samples: int = 0
    first_failure_time: float | None = None
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.status != "failed"


@dataclass(frozen=True)
class FeasibilityReport:
    feasible: bool
    checks: tuple[CheckResult, ...]
    min_normal_force: float = field(default=float("nan"))  # N, smallest foot normal force
    torque_model: str = "min_norm"  # which foot forces gave the torques (TORQUE_MODELS)

    def __getitem__(self, name: str) -> CheckResult:
        for c in self.checks:
            if c.name == name:
                return c
        raise UnknownNameError(("check",), f"no check named {name!r}; checks are {list(CHECKS)}")

    def __iter__(self) -> Iterator[CheckResult]:
        return iter(self.checks)

    @property
    def failed(self) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if c.status == "failed")

    @property
    def first_failure(self) -> CheckResult | None:
        """The failed check whose first failing sample is earliest (ties: check order)."""
        failed = self.failed
        if not failed:
            return None
        return min(failed, key=lambda c: (c.first_failure_time or 0.0, CHECKS.index(c.name)))

    def summary(self) -> str:
        if self.feasible:
            return "feasible"
        parts = []
        for c in self.failed:
            w = c.worst
            where = f" at {w.joint or w.leg or '-'}, t = {w.time:.4f} s" if w else ""
            parts.append(f"{c.name}{where}: {c.detail}")
        return "infeasible: " + "; ".join(parts)


def joint_names(support: tuple[str, ...]) -> np.ndarray:
    return np.array([[f"{leg}.{j}" for j in JOINT_NAMES] for leg in support])


class ReportBuilder:
    """Builds each check's :class:`CheckResult` on one trajectory's samples."""

    def __init__(self, t: np.ndarray, support: tuple[str, ...], engine: str = "compiled") -> None:
        self.t = t  # (n,) s
        self.support = support
        self.joint_names = joint_names(support)
        # the scan of each check's ratios, and the checks' own passes where they have one
        self.compiled = engines.compiled(engine)

    def from_ratio(
        self,
        name: Check,
        ratio: np.ndarray,
        value: np.ndarray,
        limit: np.ndarray,
        margin: np.ndarray,
        detail: str,
    ) -> CheckResult:
        """A check from a ``(n, m, 3)`` or ``(n, m)`` or ``(n,)`` ratio array (> 1 fails; NaN
        counts as inf). ``value``, ``limit`` and ``margin`` broadcast to the ratio's shape; only
        their worst element is read."""
        r = np.asarray(ratio, dtype=float)
        n = len(self.t)
        flat = np.ascontiguousarray(r.reshape(n, -1))
        if self.compiled:
            from . import report_kernel

            i, worst_ratio, n_failed, first_row = report_kernel.scan_ratios(flat)
        else:
            i, worst_ratio, n_failed, first_row = scan_ratios(flat)
        where = np.unravel_index(i, r.shape)

        def pick(a: np.ndarray) -> float:
            a = np.asarray(a)  # broadcast to r's shape: read the element the worst one sees
            at = where[r.ndim - a.ndim :]
            return float(a[tuple(w if s > 1 else 0 for w, s in zip(at, a.shape, strict=True))])

        scan = (i, worst_ratio, n_failed, first_row)
        return self.from_scan(name, r.shape, scan, pick(value), pick(limit), pick(margin), detail)

    def from_scan(
        self,
        name: Check,
        shape: tuple[int, ...],
        scan: tuple[int, float, int, int],
        value: float,
        limit: float,
        margin: float,
        detail: str,
    ) -> CheckResult:
        """A check from the scan of its ratios (:func:`scan_ratios`' four answers) over an array
        of ``shape`` ``(n, m, 3)``, ``(n, m)`` or ``(n,)``, with the worst element's value, limit
        and margin (a check's own compiled pass scans its ratios without making them)."""
        i, worst_ratio, n_failed, first_row = scan
        n = len(self.t)
        k, col = divmod(i, int(np.prod(shape[1:])))
        leg = joint = None
        if len(shape) >= 2:
            li = col // 3 if len(shape) == 3 else col
            leg = self.support[li]
            if len(shape) == 3:
                joint = str(self.joint_names[li, col % 3])
        worst = WorstCase(
            time=float(self.t[k]),
            sample=int(k),
            value=value,
            limit=limit,
            margin=margin,
            ratio=worst_ratio,
            leg=leg,
            joint=joint,
        )
        first = float(self.t[first_row]) if n_failed else None
        return CheckResult(
            name, "failed" if n_failed else "passed", worst, n_failed, n, first, detail
        )


def scan_ratios(flat: np.ndarray) -> tuple[int, float, int, int]:
    """Ratios ``flat (n, c)`` (a sample per row; > 1 or NaN fails) → the flat index of the worst
    element and its ratio (the first maximum; where a ratio is NaN or +inf, the first such
    element, as +inf), the number of failing samples and the first of them (−1: none). The
    numpy form of :func:`planners.report_kernel.scan_ratios`."""
    fail = (~(flat <= 1.0)).any(axis=1)  # NaN fails
    n_failed = int(fail.sum())
    i = int(np.argmax(flat))  # the first maximum, or the first NaN
    worst = float(flat.flat[i])
    if not worst < np.inf:  # NaN as inf: the first element that is either
        i, worst = int(np.argmax(~(flat < np.inf))), np.inf
    return i, worst, n_failed, int(np.argmax(fail)) if n_failed else -1


class StageClock:
    """Seconds since the last lap, recorded under each stage's name into ``timings`` (nothing
    without it). Called with a value, it laps and returns the value, so that a check is
    clocked where it is made."""

    def __init__(self, timings: dict[str, float] | None) -> None:
        # no clock read without timings: the verifier's cost stays what it was
        self.timings, self.last = timings, time.perf_counter() if timings is not None else 0.0

    def lap(self, name: str) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            self.timings[name] = now - self.last
            self.last = now

    def __call__(self, name: str, value: _T) -> _T:
        self.lap(name)
        return value


SCALE_OF_CHECK = {  # a rate check → the limit class a back-end scales to relieve it
    Check.JOINT_VELOCITY: "velocity",
    Check.JOINT_ACCELERATION: "acceleration",
    Check.JOINT_JERK: "jerk",
    Check.JOINT_TORQUE: "torque",
    Check.TORQUE_SPEED: "torque_speed",
}
# the same, named as the limit a user raises: the torque-speed line's is the stall torque
LIMIT_OF_CHECK = {**SCALE_OF_CHECK, Check.TORQUE_SPEED: "tau_stall"}


def limit_scales(report: FeasibilityReport, T: float, details: dict[str, Any], message: str) -> str:
    """A fixed T that fails rate checks: by how much each limit class would have to grow to admit
    it (the worst ratio on the verifier's grid: exact there, as every such check is |value| ≤
    scale × limit), in ``details["limit_scales"]`` and the message. A back-end that keeps to
    limits of its own gives them in ``details["own_limit_scales"]`` (``floor``: a scale per
    class it needs at least, ``margin``: a factor on every scale, ``basis``: what the scales
    are of, ``bases``: a limit it defaulted, per class)."""
    own = details.pop("own_limit_scales", {})
    scales = {
        LIMIT_OF_CHECK[c.name]: c.worst.ratio
        for c in report.failed
        if c.name in LIMIT_OF_CHECK and c.worst is not None
    }
    for name, k in own.get("floor", {}).items():
        scales[name] = max(scales.get(name, 0.0), k)
    scales = {name: k * own.get("margin", 1.0) for name, k in scales.items()}
    others = [str(c.name) for c in report.failed if c.name not in LIMIT_OF_CHECK]
    if not scales:
        return message
    info: dict[str, Any] = {"T": T, "scales": scales, "not_relieved_by_limits": others}
    info.update({k: own[k] for k in ("basis", "bases") if k in own})
    details["limit_scales"] = info
    text = ", ".join(f"{k} ×{v:.4g}" for k, v in scales.items())
    why = f"to admit T = {T:.4g} s the limits would need {text}"
    return f"{message}; {why}" if message else why
