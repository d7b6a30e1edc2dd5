"""Baselines from the paper's strategy table: ``step`` and ``linear``. They exist to be compared
against; their reports show their discontinuities as they are.

Sampled honestly: the robot is at rest before t = 0 and after t = T, so a rate that jumps shows
as a jump between samples, with the implied acceleration (the jump over one sample period) at the
sample where it happens.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from ..errors import SampleCapError
from ..options import BackendOptions
from ..planning import (
    MAX_T,
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
    output_sample_count,
)
from ..planning import output_grid as time_grid
from ..robot import JOINT_NAMES
from ..trajectory import Trajectory
from .kit import (
    map_path,
    path_derivatives,
    straight_path,
)
from .violation import check_straight_path


def _jumps(traj: Trajectory) -> dict[str, Any]:
    """Largest change of q̇ between consecutive samples, and where."""
    dqd = np.abs(np.diff(traj.qd, axis=0)).reshape(traj.n - 1, -1)
    if not np.isfinite(dqd).any():  # every sample unreachable: nothing to measure
        return {"max_velocity_jump": None, "at_time": None, "joint": None}
    k, c = np.unravel_index(int(np.nanargmax(dqd)), dqd.shape)
    return {
        "max_velocity_jump": float(dqd[k, c]),
        "at_time": float(traj.t[k + 1]),
        "joint": traj.joint_names[c],
    }


class StepBackend:
    """Instantaneous setpoint: the body pose jumps to the goal between the first two samples."""

    info: ClassVar[BackendInfo] = BackendInfo(
        name="step",
        summary="baseline: instantaneous setpoint (the paper's step function)",
        baseline=True,
        minimal_duration=False,
    )
    options: ClassVar[type[BackendOptions]] = BackendOptions  # none of its own

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        opt = problem.options
        T = opt.duration if opt.duration is not None else 10 * opt.dt
        t = _samples(problem, T)
        s = (t > 0).astype(float)  # 0 at t = 0, 1 after
        zero = np.zeros_like(t)
        traj = map_path(problem, straight_path(problem), t, s, zero, zero).trajectory
        dt = np.diff(t)[:, None, None]
        # the rates a controller sees: backward differences of the jump
        qd = np.concatenate([np.zeros_like(traj.q[:1]), np.diff(traj.q, axis=0) / dt])
        qdd = np.concatenate([np.zeros_like(traj.q[:1]), np.diff(qd, axis=0) / dt])
        traj = replace(traj, qd=qd, qdd=qdd)
        return BackendOutput(Status.OK, traj, "baseline", {"T": T, **_jumps(traj)})


class LinearBackend:
    """Linear interpolation of the pose: constant rates, which jump at both ends."""

    info: ClassVar[BackendInfo] = BackendInfo(
        name="linear",
        summary="baseline: linear interpolation, T from the velocity limits (rates jump at ends)",
        baseline=True,
    )
    options: ClassVar[type[BackendOptions]] = BackendOptions  # none of its own

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        violation = check_straight_path(problem)
        if violation is not None:
            return BackendOutput(
                Status.INFEASIBLE, None, "path leaves Q_N", {"violation": violation}
            )
        opt = problem.options
        path = straight_path(problem)
        if opt.duration is not None:
            T = opt.duration
        else:
            d1 = path_derivatives(problem, path, np.linspace(0.0, 1.0, 1001)).d1
            with np.errstate(over="ignore"):
                use = np.abs(d1) / problem.limits.velocity
            T = max(float(np.max(use)), opt.min_duration, opt.dt)
            if not T <= MAX_T:
                _, leg, j = np.unravel_index(int(np.argmax(use)), use.shape)
                joint = f"{problem.stance.support[leg]}.{JOINT_NAMES[j]}"
                why = (
                    f"T = {T:.4g} s from the velocity limit of {joint}, past the longest "
                    f"transition planned ({MAX_T:g} s)"
                )
                return BackendOutput(Status.LIMITS_TOO_TIGHT, None, why, {"T": T})
        t = _samples(problem, T)
        dt = t[1] - t[0]
        sd = np.full_like(t, 1.0 / T)
        sd[0] = sd[-1] = 0.0  # at rest before and after
        sdd = np.zeros_like(t)
        sdd[0], sdd[-1] = (1.0 / T) / dt, -(1.0 / T) / dt  # the jumps, over one sample
        traj = map_path(problem, path, t, t / T, sd, sdd).trajectory
        return BackendOutput(Status.OK, traj, "baseline", {"T": T, **_jumps(traj)})


def _samples(problem: PlanningProblem, T: float) -> np.ndarray:
    """The baseline's own samples (it is verified on them), refused over the sample cap."""
    opt = problem.options
    n = output_sample_count(T, opt.dt)
    if n > opt.max_samples:
        raise SampleCapError(n, opt.max_samples, T, opt.dt)
    return time_grid(T, opt.dt)
