"""The QP of one step of ``min_time``'s SQP (:mod:`.timed`): a primal working set over the
Schur complement of a positive definite Hessian (:func:`step_qp`), and where that does not
settle (degenerate rows, cycling), the same QP by daqp's dual active set on a growing set of
rows (:func:`dual_qp`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from .active import ACTIVE_SET_BACKOFF
from .reduced import independent
from .transcription import QP_ROWS

QP_CHANGES = 200  # working-set changes within one step's QP (a moving start's first needs over 60)
QP_GENERATIONS = 20  # daqp's solves of one QP, each with rows the last one violated added
QP_ADD = 64  # rows added at once (most violated first)
RHO_TRIES = 12  # tenfold increases of ρ (then of a multiple of the identity) before giving up


@dataclass(frozen=True)
class StepRows:
    """The node rows at a step's iterate: their values ``g`` (node-major) and bounds, the bound
    of the step of T, and the daqp solver of the structure (None: none built)."""

    g: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    T_step: float  # s
    solver: Any


def factor(H: np.ndarray, A: np.ndarray) -> tuple[Any, float, np.ndarray]:
    """A Cholesky factor of H + ρ AᵀA (ρ = 0 first, then growing tenfold), else of a further
    multiple of the identity added: (factor, ρ, the matrix factored). Raises LinAlgError where
    none succeeds."""
    if not np.all(np.isfinite(H)):
        raise np.linalg.LinAlgError("a Hessian that is not finite")
    scale = max(float(np.abs(H).max()), 1e-12)
    AtA = A.T @ A
    rho, k = 0.0, scale / max(float(np.abs(AtA).max()), 1e-300) * 1e-6
    for _ in range(RHO_TRIES):
        M = H + rho * AtA
        try:
            return sla.cho_factor(M), rho, M
        except np.linalg.LinAlgError:
            rho = k if rho == 0.0 else 10 * rho
    eye = np.eye(len(H))
    delta = scale * 1e-8
    for _ in range(RHO_TRIES):
        M = H + rho * AtA + delta * eye
        try:
            return sla.cho_factor(M), rho, M
        except np.linalg.LinAlgError:
            delta *= 10
    raise np.linalg.LinAlgError("no positive definite Hessian")


def step_qp(
    rows_at: StepRows,
    H: np.ndarray,
    grad: np.ndarray,
    A_all: np.ndarray,
    goal: tuple[np.ndarray, np.ndarray],
    active: dict[int, bool],
    deadline: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The step's QP: min ½ dᵀ H d + ∇fᵀ d subject to the goal linearised (A_goal d = b_goal),
    every node row's linearisation ``A_all (r, n)`` within its bounds (moved in by the back-off)
    and |ΔT| ≤ the step's bound (a last row), by a primal working set ``active`` (updated in
    place), else by daqp (:func:`dual_qp`). Returns (d, ν, the working set's rows, λ), None
    where neither settles or the deadline passes. Raises LinAlgError."""
    A_goal, b_goal = goal
    T_row = np.zeros((1, A_all.shape[1]))
    T_row[0, -1] = 1.0
    A_all = np.vstack([A_all, T_row])
    lo = np.append(rows_at.lo + ACTIVE_SET_BACKOFF, -rows_at.T_step)
    hi = np.append(rows_at.hi - ACTIVE_SET_BACKOFF, rows_at.T_step)
    g = np.append(rows_at.g, 0.0)

    def held() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The working set's rows, which bound each holds, and the goal's and their rows as
        equalities A d = b."""
        rows = np.fromiter(active, dtype=int)
        upper = np.array([active[r] for r in rows.tolist()], dtype=bool)
        A = np.vstack([A_goal, A_all[rows]])
        b = np.concatenate([b_goal, np.where(upper, hi[rows], lo[rows]) - g[rows]])
        return rows, upper, A, b

    _, _, A0, b0 = held()
    # ρ A0ᵀ (A0 d − b0) added: zero on the rows held, so their QP's answer is the same
    cho, rho, M = factor(H, A0)
    q = grad - rho * A0.T @ b0
    Hg = sla.cho_solve(cho, q)
    for _ in range(QP_CHANGES):
        if time.perf_counter() > deadline:
            return None
        rows, upper, A, b = held()
        HA = sla.cho_solve(cho, A.T)
        lam_all = np.linalg.solve(A @ HA, -(b + A @ Hg))
        d = -Hg - HA @ lam_all
        lam = lam_all[len(b_goal) :]
        wrong = np.where(upper, -lam, lam)  # > 0: the wrong sign
        lin = g + A_all @ d
        excess = np.maximum(lo - lin, lin - hi)
        excess[rows] = -np.inf
        violated = np.flatnonzero(excess > 1e-12)
        if wrong.size and wrong.max() > 0:
            del active[int(rows[np.argmax(wrong)])]
            continue
        if not len(violated):
            return d, lam_all[: len(b_goal)], rows, lam
        order = violated[np.argsort(-excess[violated])]
        for r in order[:8].tolist():  # the most violated row independent of those held
            if independent(A, A_all[r][None])[0]:
                active[r] = bool(lin[r] > hi[r])
                break
        else:
            break
    # degenerate or cycling: the same QP by a dual active-set solver (daqp)
    seed = violated[np.argsort(-excess[violated])]
    return dual_qp(rows_at.solver, M, q, goal, (A_all, lo - g, hi - g), active, seed)


def dual_qp(
    solver: Any,
    M: np.ndarray,
    q: np.ndarray,
    goal: tuple[np.ndarray, np.ndarray],
    rows: tuple[np.ndarray, np.ndarray, np.ndarray],
    active: dict[int, bool],
    seed: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """min ½ dᵀ M d + qᵀ d subject to A_goal d = b_goal and lo ≤ A d ≤ hi (``rows``: A, lo,
    hi; M positive definite) by ``solver`` (daqp): on the rows held and the first ``QP_ADD``
    of ``seed`` (rows most violated first), then with the ``QP_ADD`` rows its answer violates
    most added, at most ``QP_ROWS`` at once (the rest padded free). As :func:`step_qp`, with
    ``active`` set to the rows whose multiplier is not zero; None where daqp does not succeed
    or the rows do not fit."""
    if solver is None:
        return None
    (A_goal, b_goal), (A, lo, hi) = goal, rows
    keep = np.union1d(np.fromiter(active, dtype=int), seed[:QP_ADD]).astype(int)
    n, e = M.shape[0], len(b_goal)
    for _ in range(QP_GENERATIONS):
        k = len(keep)
        if k > QP_ROWS:
            return None
        A_k, lo_k, hi_k = (
            np.zeros((QP_ROWS, n)),
            np.full(QP_ROWS, -np.inf),
            np.full(QP_ROWS, np.inf),
        )
        A_k[:k], lo_k[:k], hi_k[:k] = A[keep], lo[keep], hi[keep]
        sol = solver(
            h=M,
            g=q,
            a=np.vstack([A_goal, A_k]),
            lba=np.concatenate([b_goal, lo_k]),
            uba=np.concatenate([b_goal, hi_k]),
        )
        if not solver.stats().get("success"):
            return None
        d, lam_a = np.asarray(sol["x"]).ravel(), np.asarray(sol["lam_a"]).ravel()
        lin = A @ d
        excess = np.maximum(lo - lin, lin - hi)
        excess[keep] = -np.inf
        out = np.flatnonzero(excess > 1e-12)
        if len(out):  # the most violated join
            keep = np.union1d(keep, out[np.argsort(-excess[out])][:QP_ADD])
            continue
        lam = lam_a[e : e + k]
        at = np.flatnonzero(lam)
        active.clear()
        active.update((int(r), bool(v > 0)) for r, v in zip(keep[at], lam[at], strict=True))
        return d, lam_a[:e], keep[at], lam[at]  # λ > 0: at the upper bound
    return None
