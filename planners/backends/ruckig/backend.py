"""The ``ruckig`` back-end: the scaling rounds and Ruckig's answers as statuses (the package
docstring has the method)."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from ...options import BackendOptions
from ...planning import BackendInfo, BackendOutput, PlanningProblem, Status, verification_grid
from ..kit import INF, MIN_T, PostureEnds, hold, is_null_move, rate_ratios, rescale
from .limits import posture_limits
from .profile import Motion, Profile

MAX_ROUNDS = 8
USE_TARGET = 0.98  # stop once the binding joint limit is used to this share
DEFAULT_JERK_RAMP_S = 0.05  # no jerk limit given: a_max reached in 50 ms


class RuckigBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="ruckig",
        summary="jerk-limited, time-optimal (Ruckig) in posture space from any start state; "
        "phase-synchronised straight path from rest",
        moving_start=True,
        paths=("euler",),
    )
    options: ClassVar[type[BackendOptions]] = BackendOptions  # none of its own

    def warm_up(self) -> None:
        import ruckig  # noqa: F401

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        st, lim = problem.start, problem.limits
        ends = PostureEnds.of(problem)
        jerk_given = bool(np.isfinite(lim.jerk).all())
        jerk = lim.jerk if jerk_given else lim.acceleration / DEFAULT_JERK_RAMP_S
        source = (
            "limits"
            if jerk_given
            else (f"default: acceleration limit / {DEFAULT_JERK_RAMP_S} s (none given)")
        )
        details: dict[str, Any] = {
            "dofs": ["yaw", "pitch", "roll", "x", "y", "z"][: ends.d],
            "synchronization": "phase" if st.at_rest else "time",
            "jerk_limit": {"rad_s3": jerk.tolist(), "source": source},
        }
        if is_null_move(problem):
            return hold(problem, details)
        base = posture_limits(problem, ends.x0, ends.v0, ends.x1, ends.d, jerk)
        details["posture_limits"] = {k: v.tolist() for k, v in base.items()}
        found = _scaling_rounds(problem, ends, base, details, deadline)
        if isinstance(found, BackendOutput):
            return found
        profile, scale, rounds = found
        opt = problem.options
        details.update(T=profile.duration, rounds=len(rounds), round_log=rounds, scale=scale)
        if opt.duration is not None and profile.duration > opt.duration * (1 + 1e-9):
            details["min_feasible_T"] = profile.duration
            why = (
                f"T = {opt.duration:.4f} s is shorter than the jerk-limited minimum "
                f"{profile.duration:.4f} s"
            )
            return BackendOutput(Status.INFEASIBLE, None, why, details)
        motion = Motion(problem, profile, ends.d)
        return BackendOutput(Status.OK, details=details, motion=motion, duration=profile.duration)


def _input(ruckig: Any, problem: PlanningProblem, ends: PostureEnds) -> Any:
    """Ruckig's input: the start state, the goal at rest, the synchronisation and minimum T."""
    d, opt = ends.d, problem.options
    inp = ruckig.InputParameter(d)
    inp.current_position, inp.current_velocity = ends.x0.tolist(), ends.v0.tolist()
    inp.current_acceleration = ends.a0.tolist()
    inp.target_position = ends.x1.tolist()
    inp.target_velocity, inp.target_acceleration = [0.0] * d, [0.0] * d
    at_rest = problem.start.at_rest
    inp.synchronization = ruckig.Synchronization.Phase if at_rest else ruckig.Synchronization.Time
    if opt.duration is not None:
        inp.minimum_duration = opt.duration
    else:  # a tiny move still takes the shortest duration planned (as the quintic's)
        inp.minimum_duration = max(opt.min_duration, MIN_T)
    return inp


def _scaling_rounds(
    problem: PlanningProblem,
    ends: PostureEnds,
    base: dict[str, np.ndarray],
    details: dict[str, Any],
    deadline: float,
) -> tuple[Profile, dict[str, float], list[dict[str, Any]]] | BackendOutput:
    """Ruckig under the posture limits, scaled in rounds (the kit's :func:`rescale`) until the
    binding joint limit is used to ``USE_TARGET`` and none is exceeded: (best profile, its
    scales, the rounds), or why not."""
    import ruckig  # only here: the back-end that needs it

    d = ends.d
    scale = {"velocity": 1.0, "acceleration": 1.0, "jerk": 1.0}
    rounds: list[dict[str, Any]] = []
    otg, inp = ruckig.Ruckig(d), _input(ruckig, problem, ends)
    best: tuple[Profile, dict[str, float]] | None = None
    while len(rounds) < MAX_ROUNDS:
        if time.perf_counter() > deadline:
            if best is not None:
                break
            why = f"budget ran out after {len(rounds)} scaling rounds"
            return BackendOutput(Status.BUDGET_EXCEEDED, None, why, {**details, "rounds": rounds})
        inp.max_velocity = (base["velocity"] * scale["velocity"]).tolist()
        inp.max_acceleration = (base["acceleration"] * scale["acceleration"]).tolist()
        inp.max_jerk = (base["jerk"] * scale["jerk"]).tolist()
        traj = ruckig.Trajectory(d)
        failed = _calculate(ruckig, otg, inp, traj, {**details, "rounds": rounds})
        if failed is not None:
            return failed
        profile = Profile.of(traj, d)
        ratios = _rate_ratios(problem, profile, d)
        rounds.append({"T": profile.duration, "scale": dict(scale), "ratios": ratios})
        if ratios is None:  # a foot out of reach somewhere: no scale helps, the verifier
            best = (profile, dict(scale))  # will name the leg and the instant
            break
        worst = max(ratios.values())
        if worst <= 1.0:
            if best is None or profile.duration < best[0].duration:
                best = (profile, dict(scale))
            if worst >= USE_TARGET:
                break
        # over a limit: scale that limit down by its overshoot; all within: scale each up
        # towards its own limit (bounded rounds keep the best plan within every limit)
        rescale(scale, ratios, relax=worst <= 1.0)
    if best is None:
        why = (
            f"a joint limit was still exceeded after {MAX_ROUNDS} rounds of scaling the "
            "posture limits"
        )
        return BackendOutput(Status.SOLVER_FAILED, None, why, {**details, "rounds": rounds})
    return best[0], best[1], rounds


def _calculate(
    ruckig: Any, otg: Any, inp: Any, traj: Any, info: dict[str, Any]
) -> BackendOutput | None:
    """Ruckig's calculation into ``traj``; None when it worked, else the status."""
    try:
        result = otg.calculate(inp, traj)
    except ruckig.RuckigError as e:  # invalid input, named by ruckig
        return BackendOutput(Status.SOLVER_FAILED, None, f"ruckig refused the input: {e}", info)
    except ValueError as e:  # a result code missing from the Python enum
        why = f"ruckig returned a result code unknown to its Python binding: {e}"
        return BackendOutput(Status.SOLVER_FAILED, None, why, info)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        return BackendOutput(Status.SOLVER_FAILED, None, f"ruckig: {result.name}", info)
    return None


def _rate_ratios(problem: PlanningProblem, profile: Profile, d: int) -> dict[str, float] | None:
    """Worst share used of the joint velocity, acceleration and jerk limits on the verifier's
    grid, by the verifier's own checks (:func:`planners.backends.kit.rate_ratios`); None when a
    foot is out of reach somewhere (the joint motion is undefined there).

    The torque-speed line counts against the velocity scale. The torque limit counts against
    the acceleration scale as the share its dynamic part uses of the room left at rest,
    (|τ| − |τ0|) / (τ_max − |τ0|) (τ0: the torque at rest at the same pose), which is ≤ 1
    exactly when |τ| ≤ τ_max and scales with the body's accelerations."""
    from ...metrics import trajectory_torques

    lim = problem.limits
    t = verification_grid(profile.duration)
    traj = Motion(problem, profile, d)(t)
    if not (np.isfinite(traj.qd).all() and np.isfinite(traj.qdd).all()):
        return None
    jerk_lim = lim.jerk if np.isfinite(lim.jerk).all() else lim.acceleration / DEFAULT_JERK_RAMP_S
    tau = trajectory_torques(problem.robot, problem.stance, traj)
    r = rate_ratios(t, traj.qd, traj.qdd, tau, lim, jerk_limit=jerk_lim)
    ratios = {k: r.get(k, 0.0) for k in ("velocity", "acceleration", "jerk")}
    if "torque" in r:
        m = problem.stance.n
        z = np.zeros_like(traj.acceleration)
        rest = replace(traj, acceleration=z, omega=z, omega_dot=z)
        tau0 = np.abs(trajectory_torques(problem.robot, problem.stance, rest)).reshape(len(t), -1)
        room = np.tile(lim.torque, m) - tau0
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(
                room > 0, np.maximum(np.abs(tau).reshape(len(t), -1) - tau0, 0.0) / room, np.inf
            )
        ratios["acceleration"] = max(ratios["acceleration"], min(float(np.nanmax(share)), INF))
    if "torque_speed" in r:
        ratios["velocity"] = max(ratios["velocity"], r["torque_speed"])
    return ratios
