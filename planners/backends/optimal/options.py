"""The ``optimal`` back-end's options, declared once (:mod:`planners.options`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ...errors import FieldError
from ...options import BackendOptions, option

OBJECTIVES = ("min_jerk", "min_energy", "min_time")
SOLVERS = ("auto", "ipopt", "ipopt_exact", "sqpmethod", "fatrop")
IPOPT_SOLVERS = SOLVERS[:3]  # those that run Ipopt over the NLP's own derivatives


@dataclass(frozen=True)
class OptimalOptions(BackendOptions):
    objective: Literal["min_jerk", "min_energy", "min_time"] = option(
        "min_jerk",
        help="optimal: what to minimise (min_jerk and min_energy at the given duration or the "
        "quintic's minimal T; min_time chooses T)",
    )
    nodes: int = option(40, ge=4, le=200, help="optimal: intervals of constant jerk")
    follow_path: bool = option(
        False,
        help="optimal: keep the body on the straight Euler-linear path (only the time law is "
        "optimised); false: the pose is free between start and goal",
    )
    solver: Literal["auto", "ipopt", "ipopt_exact", "sqpmethod", "fatrop"] = option(
        "auto",
        help="optimal: auto (min_jerk and min_energy by the active-set SQP first, min_time on "
        "the free pose without a jerk limit by an SQP in the jerks and T, Ipopt where they do "
        "not converge), ipopt (Ipopt alone), ipopt_exact (exact "
        "Hessian), sqpmethod (CasADi's SQP with qrqp; min_jerk only) or fatrop "
        "(structure-exploiting; min_jerk only)",
    )


# solvers that answer min_jerk only, and why not the other objectives
MIN_JERK_ONLY = {
    "fatrop": "min_time's free T and min_energy's internal forces are not laid out as stages",
    "sqpmethod": "its QP solver (qrqp) runs without a stop between SQP iterations, and on "
    "min_energy and min_time one iteration takes minutes, past any budget",
}


def check_solver(solver: str, objective: str) -> None:
    """A :class:`FieldError` on ``options.solver`` for a solver that cannot answer
    ``objective`` (within a budget)."""
    if solver in MIN_JERK_ONLY and objective != "min_jerk":
        raise FieldError(
            ("options", "solver"),
            f"{solver} solves min_jerk only, not {objective}: {MIN_JERK_ONLY[solver]}; "
            "use auto, ipopt or ipopt_exact",
        )
