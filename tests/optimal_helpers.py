"""Helpers of the ``optimal`` back-end's tests that compare a fast solver with Ipopt on the same
NLP (with the fixture ``tight_ipopt`` of conftest.py): a plan's last round's NLP, and Ipopt's
answer on it."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import numpy as np

from planners.backends.optimal import OptimalOptions, solvers
from planners.backends.optimal.layout import params, var_bounds
from planners.backends.optimal.structures import Setup, nlp_for
from planners.planning import PlanningProblem


def last_round_nlp(pr: PlanningProblem, res: Any, solver: str) -> tuple[Any, ...]:
    """The NLP of ``res``'s last round (its tightened limits) for ``solver``: (nlp, p, setup,
    T_reference)."""
    pr = replace(pr, options=pr.options.replace(solver=solver))
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    nlp, _ = nlp_for(pr, setup.d, setup.dy, own)
    last = res.details["round_log"][-1]
    T = res.details["T_reference"]
    p = params(pr, nlp, setup.x0, setup.B, setup.y_goal, T, last["scale"], last["extra"])
    return nlp, p, setup, T


def ipopt_answer(nlp: Any, p: np.ndarray, setup: Setup, w0: np.ndarray) -> tuple[np.ndarray, float]:
    """Ipopt's optimum of ``nlp`` at ``p`` from ``w0``: (w, objective); it must converge."""
    lbx, ubx = var_bounds(nlp, setup.y_start, setup.y_goal)
    args = dict(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    w, f, status, *_ = solvers.run_nlp_solver(nlp, args, time.perf_counter() + 60)
    assert status == "Solve_Succeeded", status
    return w, f
