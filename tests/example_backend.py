"""A tiny back-end, kept in the tests as the worked example of docs/architecture.md ("How to add
a back-end"): the cubic time law s(τ) = 3τ² − 2τ³ along the straight posture path, in a fixed
time of its own option ``cubic_seconds``. It is registered by a test (or by ``HEXAPOSE_BACKENDS``)
and then appears in /v1/backends, the OpenAPI schema, the SDK, the CLI and compare without any
other module being edited."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import ClassVar

import numpy as np

from planners.backends.kit import check_straight_path, map_path, straight_path, violation_message
from planners.options import BackendOptions, option
from planners.planning import BackendInfo, BackendOutput, PlanningProblem, Status
from planners.trajectory import Trajectory


@dataclass(frozen=True)
class CubicOptions(BackendOptions):
    cubic_seconds: float = option(2.0, ge=0.01, le=60.0, help="cubic: transition time T (s)")


class CubicBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="cubic",
        summary="example: the cubic time law 3τ² − 2τ³ in a fixed time (tests/example_backend.py)",
        minimal_duration=False,
    )
    options: ClassVar[type[BackendOptions]] = CubicOptions

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        violation = check_straight_path(problem)
        if violation is not None:
            return BackendOutput(Status.INFEASIBLE, None, violation_message(violation))
        opt = problem.options
        T = opt.duration if opt.duration is not None else opt.of(CubicOptions).cubic_seconds
        return BackendOutput(
            Status.OK, details={"T": T}, motion=partial(_motion, problem, T), duration=T
        )


def _motion(problem: PlanningProblem, T: float, t: np.ndarray) -> Trajectory:
    tau = t / T
    s, sd, sdd = 3 * tau**2 - 2 * tau**3, (6 * tau - 6 * tau**2) / T, (6 - 12 * tau) / T**2
    return map_path(problem, straight_path(problem), t, s, sd, sdd).trajectory
