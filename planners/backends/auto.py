"""The ``auto`` back-end: a portfolio of the light back-ends, the first verified ``ok`` returned.

The order follows the request (docs/planning.md):

- from rest: ``toppra`` (time-optimal on the straight path), then ``quintic`` (the paper's,
  smooth ends), then ``ruckig`` (jerk-limited);
- from a moving start: ``ruckig`` (any start state) first, then ``quintic`` and ``toppra``;
- with a jerk limit ``toppra`` is left out (it cannot honour one), as is any back-end whose
  paths or start the request does not fit.

Each candidate gets what is left of the request's budget; its answer is verified by the shared
verifier on the dense grid, as :func:`planners.planning.plan` does, and the first one that is
``ok`` and feasible is returned with ``details.chosen`` and ``details.attempts`` (every back-end
tried: its status, seconds and reason). ``optimal`` is not in the portfolio: it takes seconds
and runs in the service's heavy lane; ask for it by name. When no candidate succeeds the answer
is the first answering candidate's status (``budget_exceeded`` if the budget ran out before
any answered), with every reason in the message.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from ..errors import FieldError
from ..options import BackendOptions
from ..planning import (
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
    get_backend,
    verified,
    why_unfit,
)

AT_REST = ("toppra", "quintic", "ruckig")
MOVING = ("ruckig", "quintic", "toppra")


class AutoOptions(BackendOptions):
    """``auto`` has no options of its own: each candidate reads its own from the request."""


def portfolio(problem: PlanningProblem) -> list[str]:
    """The back-ends ``auto`` tries for this request, in order."""
    order = AT_REST if problem.start.at_rest else MOVING
    jerk = bool(np.isfinite(problem.limits.jerk).any())
    names = []
    for name in order:
        info = get_backend(name).info
        if (jerk and not info.jerk_limits) or why_unfit(problem, info) is not None:
            continue
        names.append(name)
    return names


class AutoBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="auto",
        summary="a portfolio: the first verified ok of toppra, the quintic and ruckig (ruckig "
        "first from a moving start, no toppra with a jerk limit); every attempt in "
        "details.attempts",
        moving_start=True,
    )
    options: ClassVar[type[BackendOptions]] = AutoOptions

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        attempts: list[dict[str, Any]] = []
        first: BackendOutput | None = None
        for name in portfolio(problem):
            if time.perf_counter() >= deadline:
                attempts.append(_attempt(name, "not_run", 0.0, "the budget was spent"))
                continue
            t0 = time.perf_counter()
            try:
                out = get_backend(name).solve(problem, deadline)
            except FieldError as e:  # the candidate refuses this request: the next one may not
                attempts.append(_attempt(name, "refused", time.perf_counter() - t0, str(e)))
                continue
            out, status, reason = _verdict(problem, out, deadline)
            attempts.append(_attempt(name, status, time.perf_counter() - t0, reason))
            if status == Status.OK.value:
                details = {**out.details, "chosen": name, "attempts": attempts}
                return replace(out, details=details, refine=None)  # refined: it stands
            if first is None:
                info = {**out.details, "of": name}
                first = replace(out, status=Status(status), details=info, refine=None)
        why = "; ".join(f"{a['backend']}: {a['status']} ({a['reason']})" for a in attempts)
        info = {"attempts": attempts}
        if first is None:  # nothing answered: refused all, or no time
            spent = any(a["status"] == "not_run" for a in attempts)
            status = Status.BUDGET_EXCEEDED if spent else Status.INFEASIBLE
            return BackendOutput(status, None, f"no back-end could plan this: {why}", info)
        message = f"no back-end of the portfolio found a verified plan: {why}"
        # the first answer's details and motion (if it gave one: a fixed T too short), for
        # plan() to verify and say what would admit it (details.limit_scales; ``of`` says whose)
        return replace(first, message=message, details={**first.details, **info})


def _attempt(name: str, status: str, seconds: float, reason: str) -> dict[str, Any]:
    return {"backend": name, "status": status, "seconds": seconds, "reason": reason}


def _verdict(
    problem: PlanningProblem, out: BackendOutput, deadline: float
) -> tuple[BackendOutput, str, str]:
    """One candidate's answer (refined, if it refines), its status and the reason, its motion
    verified on the dense grid as :func:`planners.planning.plan` does."""
    if out.status != Status.OK:
        return out, out.status.value, out.message
    if out.motion is None:
        return out, Status.SOLVER_FAILED.value, "no motion"
    out, _, report = verified(problem, out, deadline)
    if report is None or out.status != Status.OK:
        return out, out.status.value, out.message
    if not report.feasible:
        return out, Status.INFEASIBLE.value, report.summary()
    return out, Status.OK.value, out.message or "verified"
