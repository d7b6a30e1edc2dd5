"""The ``toppra`` back-end: checks, the tighten-and-retry rounds, statuses (the package docstring
has the method)."""

from __future__ import annotations

import math
import time
from collections.abc import Generator
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from ...errors import FieldError
from ...options import BackendOptions, option
from ...paths import PosturePath
from ...planning import (
    MAX_T,
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
    list_backends,
    verification_grid,
)
from ...statics import support_torques
from ...trajectory import Trajectory
from ..kit import (
    MIN_T,
    Refinements,
    hold,
    map_motion,
    map_path,
    rate_ratios,
    refining,
    report_ratios,
    rescale,
    rest_to_rest_bound,
    start_path_speed,
    straight_path,
)
from ..violation import check_straight_path, violation_message
from .path import (
    X_REF_CEILING,
    X_REF_FLOOR,
    JointPath,
    Profile,
    constraints,
    joint_path,
    load_toppra,
    path_scale,
    torque_at_rest,
    velocity_bounds,
)

DEFAULT_GRIDPOINTS = 200
MAX_ROUNDS = 10
PRE_TIGHTEN = 2e-5  # relative: the usual overshoot between gridpoints, so one round mostly does
TINY_T = 1e-3 * MIN_T  # s: a motion this short at its limits is below TOPP-RA's numbers
SCALES = ("velocity", "acceleration", "torque", "torque_speed")


@dataclass(frozen=True)
class ToppraOptions(BackendOptions):
    gridpoints: int | None = option(
        None, ge=10, le=5000, help="toppra: path stages (default 200, uniform in σ)"
    )


@dataclass
class _Search:
    """The state of one request's TOPP-RA rounds."""

    problem: PlanningProblem
    jp: JointPath
    grid: np.ndarray  # (k + 1,) σ gridpoints
    d1: np.ndarray  # (k + 1, 3m) q' at the gridpoints
    tau: np.ndarray  # (k + 1, 3m) quasi-static torques there
    sd0: float  # the start's path speed
    scale: dict[str, float] = field(default_factory=dict)
    rounds: list[dict[str, Any]] = field(default_factory=list)
    data: Any = None  # toppra's problem data of the last round (its path coordinate s = k σ)

    @property
    def k(self) -> float:
        """toppra's path coordinate is s = k σ (:func:`.path.path_scale`)."""
        return path_scale(self.d1, self.problem.limits.acceleration)

    def x_ref_clipped(self, x_ref: np.ndarray) -> np.ndarray:
        """ṡ² where the torque-speed line is linearised, in σ, kept within toppra's range in s."""
        return np.clip(x_ref, X_REF_FLOOR / self.k**2, X_REF_CEILING / self.k**2)


class ToppraBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="toppra",
        summary="time-optimal (TOPP-RA) along the straight posture path under joint velocity, "
        "acceleration and torque-speed limits; no jerk limit",
        moving_start=True,  # only along the path (else refused, pointing to ruckig)
        jerk_limits=False,
    )
    options: ClassVar[type[BackendOptions]] = ToppraOptions

    def warm_up(self) -> None:
        load_toppra()  # toppra imports matplotlib at import: pay it at a worker's start

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        if np.isfinite(problem.limits.jerk).any():
            others = [b.name for b in list_backends() if b.jerk_limits and not b.baseline]
            raise FieldError(
                ("limits", "jerk"),
                f"TOPP-RA cannot honour a jerk limit; back-ends that do: {', '.join(others)}",
            )
        path = straight_path(problem)
        sd0 = start_path_speed(problem, path)
        violation = check_straight_path(problem)
        if violation is not None:
            return BackendOutput(
                Status.INFEASIBLE, None, violation_message(violation), {"violation": violation}
            )
        n_grid = problem.options.of(ToppraOptions).gridpoints or DEFAULT_GRIDPOINTS
        grid = np.linspace(0.0, 1.0, n_grid + 1)
        jp = joint_path(problem, path)
        q, d1, _, tau = jp.evaluate(grid)
        details: dict[str, Any] = {
            "gridpoints": {"stages": n_grid, "rule": "uniform in σ (options.gridpoints)"},
        }
        if not np.any(d1) and not np.any(q[-1] - q[0]):  # nothing moves
            return hold(problem, details)
        T_low, limit, joint = rest_to_rest_bound(problem, (q[-1] - q[0]).reshape(-1, 3))
        if sd0 == 0.0 and not T_low <= MAX_T:  # a limit ~ 0: say which, before toppra fails
            why = (
                f"the motion takes at least {T_low:.4g} s under the {limit.replace('_', ' ')} "
                f"limit of {joint}, past the longest transition planned ({MAX_T:g} s)"
            )
            return BackendOutput(Status.LIMITS_TOO_TIGHT, None, why, {**details, "T_min": T_low})
        too_tight = torque_at_rest(problem, grid, tau)
        if too_tight is not None:
            info = {**details, "torque_at_rest": too_tight[1]}
            return BackendOutput(Status.LIMITS_TOO_TIGHT, None, too_tight[0], info)
        search = _Search(problem, jp, grid, d1, tau, sd0)
        if sd0 == 0.0 and T_low < TINY_T:
            return _finish(search, path, _tiny(search, details), details)
        rounds = _rounds(search, details, deadline)
        if problem.options.duration is None:  # the verifier's report measures each round
            return refining(_outputs(search, path, rounds, details))
        try:  # a fixed duration: the optimum first, each round measured here
            used = profile_ratios(problem, jp, next(rounds))
            while True:
                used = profile_ratios(problem, jp, rounds.send(used))
        except StopIteration as stop:
            best: Profile | BackendOutput = stop.value
        if isinstance(best, BackendOutput):
            return best
        return _finish(search, path, best, details)


# yields each round's profile, is sent its worst share of each rate limit on the verifier's
# grid, and returns the best profile within every limit, or why there is none
Rounds = Generator[Profile, dict[str, float], "Profile | BackendOutput"]


def _outputs(
    search: _Search, path: PosturePath, rounds: Rounds, details: dict[str, Any]
) -> Refinements:
    """The time-optimal answer of each round, measured by the verifier's report of it (the kit's
    :func:`refining`); an earlier round's best is given once more, to be verified again."""
    try:
        last = next(rounds)
        while True:
            report = yield _finish(search, path, last, details)
            last = rounds.send(report_ratios(report))
    except StopIteration as stop:
        best: Profile | BackendOutput = stop.value
    if isinstance(best, BackendOutput):
        return best
    if best is not last:
        return _finish(search, path, best, details)
    details["rounds"] = len(search.rounds)  # the verified output stands, its log complete
    return None


def _rounds(search: _Search, details: dict[str, Any], deadline: float) -> Rounds:
    """TOPP-RA, then the rate limits on the verifier's grid: a limit over between gridpoints is
    tightened by its overshoot (the kit's :func:`rescale`) and the path solved again; with the
    torque-speed line binding, it is re-linearised at the profile found until T stops falling.
    A generator (:data:`Rounds`): the caller measures each profile, by the verifier's report or
    :func:`profile_ratios`."""
    lim, jp = search.problem.limits, search.jp
    search.scale = dict.fromkeys(SCALES, 1.0 - PRE_TIGHTEN)
    toppra = load_toppra()
    # where the torque-speed line is linearised first: the profile its value at rest allows
    with np.errstate(divide="ignore"):
        v_rest = velocity_bounds(lim, jp.m, search.tau, search.scale)
        x_ref = np.min(
            np.where(np.abs(search.d1) > 0, (v_rest / np.abs(search.d1)) ** 2, np.inf), axis=1
        )
    x_ref = search.x_ref_clipped(x_ref)
    best: Profile | None = None
    rounds = search.rounds
    while len(rounds) < MAX_ROUNDS:
        if time.perf_counter() > deadline:
            if best is not None:
                break
            why = f"budget ran out after {len(rounds)} TOPP-RA rounds"
            return BackendOutput(Status.BUDGET_EXCEEDED, None, why, {**details, "rounds": rounds})
        profile = _one_round(toppra, search, x_ref, details)
        if isinstance(profile, BackendOutput):
            return profile
        used = yield profile
        scale_before = dict(search.scale)
        over = rescale(search.scale, used)
        rounds.append({"T": profile.duration, "scale": scale_before, "overshoot": over})
        if over:
            continue
        gain = math.inf if best is None else best.duration - profile.duration
        if best is None or profile.duration < best.duration:
            best = profile
        if used.get("torque_speed", 0.0) < 0.99 or gain <= 1e-4 * profile.duration:
            break  # the line is not what binds, or re-linearising no longer gains
        x_ref = search.x_ref_clipped(profile.sd**2)  # re-linearise where it now runs
    if best is None:
        why = f"a limit was still exceeded after {MAX_ROUNDS} tightening rounds"
        return BackendOutput(Status.SOLVER_FAILED, None, why, {**details, "rounds": rounds})
    return best


def _tiny(search: _Search, details: dict[str, Any]) -> Profile:
    """A motion from rest that its limits allow in far less than MIN_T (joints moving by
    ~1e-12 rad or less, where TOPP-RA's numbers fail): constant path acceleration, then the
    same deceleration, lasting MIN_T, far inside every rate limit (plan() verifies it)."""
    search.scale = dict.fromkeys(SCALES, 1.0)
    details["tiny_motion"] = (
        f"the limits allow this motion in under {TINY_T:g} s: planned in {MIN_T:g} s at "
        "constant path acceleration and deceleration, without TOPP-RA"
    )
    grid = search.grid
    return Profile.of(grid, np.sqrt(2.0 * np.minimum(grid, 1.0 - grid))).lasting(MIN_T)


def _one_round(
    toppra: Any, search: _Search, x_ref: np.ndarray, details: dict[str, Any]
) -> Profile | BackendOutput:
    """One TOPP-RA solve at the current scales: the profile (at least MIN_T long), or why not."""
    lim, rounds = search.problem.limits, search.rounds
    k = search.k  # toppra works in s = k σ
    jp, grid = search.jp.scaled(k), search.grid * k
    try:
        instance = toppra.algorithm.TOPPRA(
            constraints(toppra, jp, lim, grid, search.tau, search.scale, x_ref * k**2),
            jp,
            gridpoints=grid,
            solver_wrapper="seidel",
        )
        _, sd_vec, _ = instance.compute_parameterization(search.sd0 * k, 0.0)  # sdd, ṡ, v
    except (TypeError, ValueError, ArithmeticError, RuntimeError) as e:
        # toppra signals some failures with `raise "string"` (a TypeError)
        return BackendOutput(
            Status.SOLVER_FAILED, None, f"toppra failed: {e!s}", {**details, "rounds": rounds}
        )
    search.data = data = instance.problem_data
    code = str(getattr(data.return_code, "name", data.return_code))
    if sd_vec is None or not np.all(np.isfinite(sd_vec)):
        why = (
            "the start's path velocity is not controllable"
            if search.sd0 > 0
            else "no time parameterisation meets the limits"
        )
        info = {**details, "rounds": rounds, "return_code": code}
        return BackendOutput(Status.INFEASIBLE, None, f"toppra: {why} ({code})", info)
    profile = Profile.of(search.grid, np.asarray(sd_vec, dtype=float) / k)  # σ̇ = ṡ / k
    if profile.duration < MIN_T:
        profile = profile.lasting(MIN_T)
    return profile


def _finish(
    search: _Search, path: PosturePath, profile: Profile, details: dict[str, Any]
) -> BackendOutput:
    """The optimal profile as the answer: scaled uniformly in time to a fixed duration or the
    minimum one (which keeps every limit), or refused below the optimum."""
    opt, lim, jp = search.problem.options, search.problem.limits, search.jp
    T_opt = profile.duration
    v = velocity_bounds(lim, jp.m, search.tau, search.scale)
    details.update(
        rounds=len(search.rounds),
        round_log=search.rounds,
        scale=search.scale,
        T_optimal=T_opt,
        phase_plane=_phase_plane(search, profile, v),
    )
    if opt.duration is not None:
        if opt.duration < T_opt * (1.0 - 1e-9):
            details["min_feasible_T"] = T_opt
            why = (
                f"T = {opt.duration:.4f} s is shorter than the time-optimal {T_opt:.4f} s on "
                "this path"
            )
            # the optimal profile squeezed into T, for plan() to verify: what it breaks, and
            # by how much each limit would have to grow (details.limit_scales)
            squeezed = profile.lasting(opt.duration)
            return BackendOutput(
                Status.INFEASIBLE,
                None,
                why,
                details,
                motion=_Motion(search.problem, path, squeezed),
                duration=squeezed.duration,
                n_breaks=len(squeezed.u) - 1,
            )
        profile = profile.lasting(opt.duration)  # uniform time scaling keeps limits
        details["t_search"] = "fixed: the optimal profile scaled uniformly in time"
    elif opt.min_duration > T_opt:
        profile = profile.lasting(opt.min_duration)
        details["t_search"] = "min_duration: the optimal profile scaled uniformly in time"
    else:
        details["t_search"] = "time-optimal"
    details["T"] = profile.duration
    return BackendOutput(
        Status.OK,
        details=details,
        motion=_Motion(search.problem, path, profile),
        duration=profile.duration,
        n_breaks=len(profile.u) - 1,
    )


class _Motion:
    """q(s(t)) on the exact path from the closed-form profile; acceleration steps at the
    gridpoints' instants, declared as ``breaks``."""

    def __init__(self, problem: PlanningProblem, path: PosturePath, profile: Profile) -> None:
        self.problem, self.path, self.profile = problem, path, profile

    def __call__(self, t: np.ndarray) -> Trajectory:
        s, sd, sdd = self.profile.at(t)
        traj = map_path(self.problem, self.path, t, s, sd, sdd).trajectory
        return replace(traj, breaks=self.profile.t[1:-1])


def profile_ratios(problem: PlanningProblem, jp: JointPath, profile: Profile) -> dict[str, float]:
    """Worst ratio of each rate limit on the verifier's grid (> 1: over), by name: the verifier's
    own checks on the joint motion q(s(t)) mapped at the same instants and its Newton–Euler
    torques, without its position, clearance, drift and consistency work. One joint pass at the
    profile's own rates: with ṡ = 1 it would need the s̈ and ṡ² torque terms apart, three wrenches
    a pose instead of one."""
    t = verification_grid(profile.duration, len(profile.u) - 1)
    s, sd, sdd = profile.at(t)
    body = jp.path.motion(s, sd, sdd)
    mm = map_motion(problem, t, body)
    traj, lim = mm.trajectory, problem.limits
    torque = None
    if np.isfinite(lim.torque).any() or np.isfinite(lim.omega_no_load).any():
        torque = support_torques(
            problem.robot,
            problem.stance.feet_world,
            traj.position,
            body.R,  # the rotations mapped (traj.R would rebuild them from the Euler angles)
            mm.jacobian,
            body.acceleration,
            body.omega,
            body.omega_dot,
        )
    no_jerk = np.full(3, np.inf)  # TOPP-RA plans no jerk (and refuses a jerk limit)
    return rate_ratios(t, traj.qd, traj.qdd, torque, lim, jerk_limit=no_jerk)


def _phase_plane(search: _Search, profile: Profile, v_grid: np.ndarray) -> dict[str, Any]:
    """σ grid; the maximum velocity curve of the velocity and torque-speed limits,
    min_j v_j(σ) / |q'_j(σ)|; the controllable set's upper bound from toppra (what the end at
    rest and the acceleration limits allow; toppra's ṡ² in its own s, back in σ); and the
    chosen σ̇(σ)."""
    grid, d1 = search.grid, search.d1
    with np.errstate(divide="ignore"):
        mvc = np.min(np.where(np.abs(d1) > 0, v_grid / np.abs(d1), np.inf), axis=1)
    K = getattr(search.data, "K", None)
    ctrl = (
        np.sqrt(np.maximum(K[:, 1], 0.0)) / search.k
        if K is not None
        else np.full(len(grid), np.nan)
    )
    return {
        "sigma": grid.tolist(),
        "sd_max": [v if math.isfinite(v) else None for v in mvc.tolist()],
        "sd_controllable": ctrl.tolist(),
        "sd": profile.sd.tolist(),
    }
