"""Posture ranges: for one stance and body pose, each body axis's feasible interval with the
other five held, and what binds at each end.

The axes are the Euler angles ψ, θ, φ (rad) and the body position x, y, z (m, world frame). Along
each axis, both ways from the pose, the failure codes of :class:`PoseChecker` are evaluated on a
grid of the search span, the twelve rays together, marching outwards in chunks that double; the
first failing sample brackets the end, and each bracket is then cut into :data:`_REFINE` pieces
per round, all rays at once, until it is narrower than ``tol``. An end is the last feasible
value found (so the interval is feasible on the grid and the end is within ``tol`` of the
boundary); past it, ``binding`` names what fails. An interval that meets its search span ends
there with ``binding`` None.

A feature of the workspace narrower than the grid's step (span / ``samples``) can be stepped
over; the default steps are 3.1 mrad and 0.5 mm on the PhantomX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..limits import Limits
from ..report import Check
from ..robot import JOINT_NAMES, Robot
from ..rotations import euler_to_matrix
from ..stance import Stance
from .grid import PoseChecker, failure_names

AXES = ("yaw", "pitch", "roll", "x", "y", "z")
_REFINE = 32  # pieces a bracket is cut into per refinement round
_FIRST_CHUNK = 64  # samples per ray of the first marching step


@dataclass(frozen=True)
class Binding:
    """What fails just past an end: the verifier's check, the leg and joint (None where the
    check is not per leg or joint), and every failure name there (``"RF.femur"``,
    ``"stability"``)."""

    check: str
    leg: str | None
    joint: str | None
    failures: tuple[str, ...]


def binding_of(failures: tuple[str, ...] | list[str]) -> Binding:
    """The first of ``failures`` (names as :func:`failure_names` gives them) as a check, leg and
    joint."""
    first = failures[0] if failures else ""
    leg, _, what = first.partition(".")
    if first == "stability":
        return Binding(str(Check.STABILITY), None, None, tuple(failures))
    if what in ("reach", "clearance"):
        return Binding(str(Check.REACHABILITY), leg, None, tuple(failures))
    if what == "singularity":
        return Binding(str(Check.SINGULARITY), leg, None, tuple(failures))
    if what in JOINT_NAMES:
        return Binding(str(Check.JOINT_POSITION), leg, first, tuple(failures))
    return Binding("unknown", None, None, tuple(failures))


@dataclass(frozen=True)
class AxisRange:
    """One axis's feasible interval ``[low, high]`` around the pose's ``value`` (rad or m, in
    absolute terms, not offsets), with the binding past each end (None: the search span)."""

    axis: str
    value: float
    low: float
    high: float
    low_binding: Binding | None
    high_binding: Binding | None


@dataclass(frozen=True)
class PostureRanges:
    """The six axes' ranges (``ranges`` in :data:`AXES` order), or, when the pose itself is
    infeasible, no ranges and the failures there."""

    feasible: bool
    failures: tuple[str, ...]
    ranges: tuple[AxisRange, ...]


def default_spans(robot: Robot) -> np.ndarray:
    """Search spans, each way, ``(6,)``: π for each angle, and for each shift twice the leg's
    reach (l1 + l2 + l3), past which no planted foot can be reached at all."""
    reach = float(np.sum(robot.link_lengths))
    return np.array([math.pi] * 3 + [2.0 * reach] * 3)


def posture_ranges(
    robot: Robot,
    stance: Stance,
    position: np.ndarray,
    euler: np.ndarray,
    limits: Limits | None = None,
    *,
    spans: np.ndarray | None = None,
    samples: int = 1024,
    tol: float = 1e-9,
) -> PostureRanges:
    """Each axis's feasible interval around the pose ``position (3,)`` m, ``euler (3,)`` rad.

    ``spans (6,)`` (default :func:`default_spans`) bounds the search each way; ``samples`` is the
    grid's size per ray (its step is span / samples), ``tol`` the width (in the axis's unit) an
    end is refined to.
    """
    checker = PoseChecker(robot, stance, limits)
    x0 = np.concatenate([np.asarray(euler, float), np.asarray(position, float)])  # (6,) E, p
    code0 = int(checker.codes(x0[None, 3:], euler_to_matrix(x0[None, :3]))[0])
    if code0:
        return PostureRanges(False, tuple(failure_names(code0)), ())
    span = default_spans(robot) if spans is None else np.asarray(spans, float)
    direction = np.concatenate([np.eye(6), -np.eye(6)]) * np.tile(span, 2)[:, None]  # (12, 6)

    def codes(rays: np.ndarray, frac: np.ndarray) -> np.ndarray:
        # fractions (r, k) of the rays ``rays (r,)`` → failure codes (r, k)
        x = x0 + frac[..., None] * direction[rays, None, :]
        x = x.reshape(-1, 6)
        return checker.codes(x[:, 3:], euler_to_matrix(x[:, :3])).reshape(frac.shape)

    lo, hi = np.zeros(12), np.ones(12)  # each ray's bracket, fractions of its span
    code_hi = np.zeros(12, dtype=np.uint64)  # the failures at hi
    hit = np.zeros(12, dtype=bool)

    def advance(rays: np.ndarray, f: np.ndarray) -> None:
        # fractions f (r, k), increasing, past lo: a ray's bracket closes on the first failure
        # in f, or its lo moves to f's last (feasible) value
        c = codes(rays, f)
        bad = c != 0
        now, k, rows = bad.any(axis=1), np.argmax(bad, axis=1), np.arange(len(rays))
        before = np.where(k > 0, f[rows, np.maximum(k - 1, 0)], lo[rays])
        hi[rays] = np.where(now, f[rows, k], hi[rays])
        lo[rays] = np.where(now, before, f[:, -1])
        code_hi[rays] = np.where(now, c[rows, k], code_hi[rays])
        hit[rays] |= now

    done, chunk = 0, _FIRST_CHUNK
    while done < samples and not hit.all():
        # march the open rays outwards in chunks that double: most ends are near the pose
        n = min(chunk, samples - done)
        rays = np.flatnonzero(~hit)
        advance(rays, np.broadcast_to((done + np.arange(1, n + 1)) / samples, (len(rays), n)))
        done, chunk = done + n, 2 * chunk
    pieces = np.arange(1, _REFINE) / _REFINE  # interior points of each bracket
    while np.any(wide := hit & (hi - lo > tol / np.tile(span, 2))):
        rays = np.flatnonzero(wide)
        advance(rays, lo[rays, None] + (hi - lo)[rays, None] * pieces)
    end = x0[np.tile(np.arange(6), 2)] + lo * np.tile(span, 2) * np.repeat([1.0, -1.0], 6)
    binds = [
        binding_of(failure_names(int(c))) if h else None for c, h in zip(code_hi, hit, strict=True)
    ]
    ranges = tuple(
        AxisRange(AXES[k], float(x0[k]), float(end[k + 6]), float(end[k]), binds[k + 6], binds[k])
        for k in range(6)
    )
    return PostureRanges(True, (), ranges)
