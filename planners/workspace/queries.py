"""Queries of the posture workspace: one pose, the straight path between two, the largest tilt,
and the paper's tripod intersection for comparison."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import convex_hull_ccw, signed_margin
from ..kinematics import IKReason, ik, normalised_manipulability
from ..limits import Limits
from ..paths import PathKind, PosturePath, unit_grid
from ..pose import feet_hip_from_pose
from ..robot import JOINT_NAMES, LEG_NAMES, Robot
from ..rotations import euler_to_matrix
from ..stance import Stance
from .grid import (
    BITS_PER_LEG,
    PoseChecker,
    failure_names,
)


@dataclass(frozen=True)
class TripodComparison:
    """Paper's ``∩ Q_T`` next to the direct Q_N on one set of poses (all arrays ``(N,)``)."""

    direct: np.ndarray  # feasible by the direct definition
    tripod: np.ndarray  # feasible by the intersection over stable tripods
    covered: np.ndarray  # every support leg belongs to some stable tripod
    any_stable_tripod: np.ndarray


def tripod_intersection(
    robot: Robot, stance: Stance, p: np.ndarray, R: np.ndarray, limits: Limits | None = None
) -> TripodComparison:
    """Evaluate the paper's tripod formulation for poses ``p (N, 3)``, ``R (N, 3, 3)``.

    A tripod T ⊂ S is stable at a pose when the CoM margin in T's triangle is ≥ the minimum; then
    ``Q_T`` requires T's three legs to be feasible. With no stable tripod the intersection is
    vacuous (every pose passes), one more reason the direct definition is used.
    """
    checker = PoseChecker(robot, stance, limits)
    lim = checker.limits
    codes = checker.codes(p, R)
    com_xy = (p + R @ robot.com)[:, :2]
    leg_ok = {
        name: (
            (codes >> np.uint64(BITS_PER_LEG * LEG_NAMES.index(name)))
            & np.uint64((1 << BITS_PER_LEG) - 1)
        )
        == 0
        for name in stance.support
    }
    tripod_ok = np.ones(len(p), dtype=bool)
    covered = {name: np.zeros(len(p), dtype=bool) for name in stance.support}
    any_stable = np.zeros(len(p), dtype=bool)
    for T in itertools.combinations(range(stance.n), 3):
        names = [stance.support[i] for i in T]
        hull = convex_hull_ccw(stance.feet_world[list(T), :2])
        stable = signed_margin(com_xy, hull) >= lim.min_stability_margin
        any_stable |= stable
        legs = np.logical_and.reduce([leg_ok[n] for n in names])
        tripod_ok &= ~stable | legs
        for n in names:
            covered[n] |= stable
    all_covered = np.logical_and.reduce(list(covered.values()))
    return TripodComparison(codes == 0, tripod_ok, all_covered, any_stable)


@dataclass(frozen=True)
class PoseFeasibility:
    """Pointwise feasibility of one pose, from IK angles (independent of :class:`PoseChecker`).

    ``q (m, 3)`` joint angles (NaN where unreachable), ``manipulability (m,)`` normalised,
    ``margin`` the signed stability margin (m), ``failures`` names as in :func:`failure_names`.
    """

    feasible: bool
    failures: tuple[str, ...]
    q: np.ndarray = field(repr=False)
    manipulability: np.ndarray = field(repr=False)
    margin: float = 0.0


def check_pose(
    robot: Robot,
    stance: Stance,
    position: np.ndarray,
    euler: np.ndarray,
    limits: Limits | None = None,
) -> PoseFeasibility:
    """Is the body pose (p, E) feasible for every support leg? Angle-based, with values."""
    lim = limits or Limits.from_robot(robot)
    idx = stance.leg_index
    R = euler_to_matrix(np.asarray(euler, float))
    p = np.asarray(position, float)
    feet_hip = feet_hip_from_pose(p, R, stance.feet_world, robot.hip_body[idx])
    sol = ik(feet_hip, robot.link_lengths, robot.eta[idx])  # angles even where links collide
    hit = ik(feet_hip, robot.link_lengths, robot.eta[idx], clearance=robot.clearance(idx)).reason
    q = sol.q
    w = normalised_manipulability(q, robot.link_lengths)
    failures: list[str] = []
    for k, leg in enumerate(stance.support):
        i = LEG_NAMES.index(leg)
        if not sol.reachable[k]:
            failures.append(f"{leg}.reach")
            continue
        for j, joint in enumerate(JOINT_NAMES):
            if not lim.q_min[i, j] <= q[k, j] <= lim.q_max[i, j]:
                failures.append(f"{leg}.{joint}")
        if hit[k] == IKReason.BODY_CLEARANCE:
            failures.append(f"{leg}.clearance")
        if w[k] < lim.manipulability_floor:
            failures.append(f"{leg}.singularity")
    margin = float(stance.stability_margin(p + R @ robot.com))
    if margin < lim.min_stability_margin:
        failures.append("stability")
    return PoseFeasibility(not failures, tuple(failures), q, w, margin)


@dataclass(frozen=True)
class PathLimit:
    """How far a straight posture path stays feasible.

    ``fraction`` ∈ [0, 1] of the path before the first violation (1.0: the whole path is
    feasible); ``failures`` names what fails just past it (empty when fraction is 1).
    """

    fraction: float
    failures: tuple[str, ...]
    start_feasible: bool


def path_limit(
    robot: Robot,
    stance: Stance,
    start: tuple[np.ndarray, np.ndarray],
    goal: tuple[np.ndarray, np.ndarray],
    *,
    kind: PathKind = "euler",
    limits: Limits | None = None,
    samples: int = 1001,
    tol: float = 1e-9,
) -> PathLimit:
    """First violation along the straight path from ``start = (p0, E0)`` to ``goal = (p1, E1)``.

    The path is sampled at ``samples`` points, then the first transition is refined by bisection
    to ``tol`` in path fraction.
    """
    checker = PoseChecker.shared(robot, stance, limits)
    path = PosturePath(
        np.asarray(start[0], float),
        np.asarray(start[1], float),
        np.asarray(goal[0], float),
        np.asarray(goal[1], float),
        kind,
    )

    def codes_at(s: np.ndarray) -> np.ndarray:
        p, R = path.poses(s)
        return checker.codes(p, R)

    s = unit_grid(samples)
    c = codes_at(s)
    if c[0] != 0:
        return PathLimit(0.0, tuple(failure_names(int(c[0]))), False)
    bad = np.nonzero(c)[0]
    if len(bad) == 0:
        return PathLimit(1.0, (), True)
    lo, hi = s[bad[0] - 1], s[bad[0]]
    code_hi = int(c[bad[0]])
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        cm = int(codes_at(np.array([mid]))[0])
        if cm == 0:
            lo = mid
        else:
            hi, code_hi = mid, cm
    return PathLimit(float(lo), tuple(failure_names(code_hi)), True)


def max_tilt(
    robot: Robot,
    stance: Stance,
    direction: float,
    *,
    yaw: float = 0.0,
    position: np.ndarray | None = None,
    limits: Limits | None = None,
    max_angle: float = math.radians(89.0),
) -> tuple[float, tuple[str, ...]]:
    """Largest feasible tilt from level in direction ``direction`` of the (θ, φ) plane.

    The tilt of magnitude a is E = (yaw, a cos(direction), a sin(direction)); direction 0 tilts
    about Y (the paper's "pitch", sideways), π/2 about X (its "roll", nose up/down). Returns the
    angle (rad) reached before the first violation and what fails there.
    """
    p = robot.default_body_position if position is None else np.asarray(position, float)
    E0 = np.array([yaw, 0.0, 0.0])
    E1 = np.array([yaw, max_angle * math.cos(direction), max_angle * math.sin(direction)])
    res = path_limit(robot, stance, (p, E0), (p, E1), limits=limits)
    return res.fraction * max_angle, res.failures
