"""The SQP of ``min_time`` (the free pose without a jerk limit, ``options.solver`` ``auto``) in
the jerks and T, before Ipopt: :func:`time_sqp`. The straight path (acceleration controls,
another transcription) and jerk limits (whose rows made its QPs cycle) go to Ipopt.

With the states eliminated, the NLP is a minimum over x = (U (N, dy), T) of
f = T / T_ref + c Σ_k h u_kᵀ M u_k (h = T / N), with the goal state and the node rows nonlinear
in x: the node states are drift(T) + S(T) U, whose entries are monomials in h (position h³,
velocity h², acceleration h per unit jerk), so their first and second derivatives by T are
exact and cheap (:class:`TimeScaled`).

At its optimum the objective's own curvature (the 1e-4 jerk term) is small beside the rows'
(their multipliers times their second derivatives), so each step is a Newton step on the
Lagrangian with its exact Hessian: the node Hessians of Ipopt's Lagrangian (``node_hess``, by
the node's variables), carried to x through ∂v/∂x, plus the states' own second derivatives by
T weighted by the rows' gradients. Each step solves the inequality QP of every node row
linearised (:mod:`.step_qp`), by a primal working set on its rows (the violated row joins, held
``ACTIVE_SET_BACKOFF`` inside its bound; a row whose multiplier has the wrong sign leaves),
each of its equality QPs by the Schur complement of a positive definite Hessian: the exact one
plus ρ Aᵀ A of the rows that held at the start of the step, which leaves the QP's answer on
them unchanged (ρ grows until the Cholesky factorisation succeeds); where that working set
does not settle (a row dependent on those held, or cycling), by daqp's dual active set on the
same QP, rows joining as its answers violate them. The working set is kept
from step to step and from a round to the next (:class:`TimeWarm`), so after the first QP
most steps change it by a row or none. A row of the QP bounds the step of T by ``T_STEP`` of
it (without it the first QP, T's objective linear, wanders through many rows); a step into
poses out of reach is halved. A fixed point (feasible, multipliers of the right sign, no
step) is a KKT point of the NLP with its active bounds moved in by the back-off. None (Ipopt
decides) where it does not converge in ``TIME_SQP_ITERATIONS``, a step's QP is not solved,
or the next step would end past the deadline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .active import ACTIVE_SET_TOL, Solution
from .buffered import Buffered
from .layout import T_BOUNDS, Nlp, pack
from .step_qp import StepRows, step_qp
from .transcription import REG_TIME

TIME_SQP_ITERATIONS = 30  # SQP steps before Ipopt takes over
T_STEP = 0.2  # the largest change of T in one step, relative to T
HALVINGS = 20  # of a step whose poses leave the IK's reach


@dataclass(frozen=True)
class TimeWarm:
    """Where a solve ended, for the next round of the same structure: x, the working set
    (node row → at its upper bound) with its multipliers, and the goal's."""

    x: np.ndarray  # (N dy + 1,): U by interval, then T
    active: dict[int, bool]
    lam: dict[int, float]
    nu: np.ndarray  # (3 dy,)


@dataclass(frozen=True)
class TimeScaled:
    """One request's NLP in x = (vec U, T): node states = drift(T) + S(T) U."""

    N: int
    dy: int
    C: np.ndarray  # (3, N+1, N): S(T) = (h³ C₀, h² C₁, h C₂), node state per unit jerk
    s0: np.ndarray  # (3, dy): the start state (y, ẏ, ÿ)
    goal: np.ndarray  # (3, dy): the goal state at rest
    M: np.ndarray  # (dy, dy): Bᵀ W² B
    c_reg: float  # REG_TIME / J_ref
    T_ref: float
    kk: np.ndarray  # (N+1,) int: the interval whose jerk node k reads
    n_v: int  # a node's variables

    @classmethod
    def of(cls, nlp: Nlp, p: np.ndarray, y_start: np.ndarray, y_goal: np.ndarray) -> TimeScaled:
        dy, N, lay = nlp.n_y, nlp.N, nlp.layout
        a = np.arange(N + 1)[:, None] - 1.0 - np.arange(N)[None, :]  # (N+1, N): k − 1 − j
        C = np.stack([1 / 6 + a / 2 + a * a / 2, 0.5 + a, np.ones_like(a)]) * (a >= 0)
        goal = np.stack([y_goal, np.zeros(dy), np.zeros(dy)])
        B = p[lay.slices["B"]].reshape(dy, -1).T  # (d, dy); stored column-major
        M = B.T @ np.diag(p[lay.slices["weights"]] ** 2) @ B
        c_reg = REG_TIME / float(p[lay.slices["J_ref"]][0])
        T_ref = float(p[lay.slices["T_ref"]][0])
        kk = np.minimum(np.arange(N + 1), N - 1)
        return cls(N, dy, C, y_start.reshape(3, dy), goal, M, c_reg, T_ref, kk, 4 * dy + 1)

    @property
    def n(self) -> int:
        return self.N * self.dy + 1

    def split(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        return x[:-1].reshape(self.N, self.dy), float(x[-1])

    def S(self, T: float, der: int = 0) -> np.ndarray:
        """(3, N+1, N): S(T) or its ``der``-th derivative by T."""
        h, N = T / self.N, self.N
        f = [
            [h**3, h**2, h],
            [3 * h**2 / N, 2 * h / N, 1 / N],
            [6 * h / N**2, 2 / N**2, 0.0],
        ][der]
        return np.stack([f[c] * self.C[c] for c in range(3)])

    def drift(self, T: float, der: int = 0) -> np.ndarray:
        """(3, N+1, dy): the node states at zero jerk, or their ``der``-th derivative by T."""
        s0, K = self.s0, self.N + 1
        r = (np.arange(K) / self.N)[:, None]  # t_k / T
        t = r * T
        zero = np.zeros((K, self.dy))
        if der == 0:
            return np.stack(
                [s0[0] + t * s0[1] + t * t / 2 * s0[2], s0[1] + t * s0[2], zero + s0[2]]
            )
        if der == 1:
            return np.stack([r * (s0[1] + t * s0[2]), r * s0[2] + zero, zero])
        return np.stack([r * r * s0[2] + zero, zero, zero])

    def states(self, x: np.ndarray) -> np.ndarray:
        U, T = self.split(x)
        return self.drift(T) + self.S(T) @ U

    def node_inputs(self, states: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(n_v, N+1): each node's variables (y, ẏ, ÿ, u, 0) as columns."""
        U = x[:-1].reshape(self.N, self.dy)
        Y = states.transpose(1, 0, 2).reshape(self.N + 1, 3 * self.dy)
        return np.concatenate([Y, U[self.kk], np.zeros((self.N + 1, 1))], axis=1).T

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """(N+1, n_v, n): ∂v_k/∂x, each node's variables by x."""
        U, T = self.split(x)
        N, dy, K = self.N, self.dy, self.N + 1
        D = np.zeros((K, self.n_v, N, dy))
        S = self.S(T)
        for i in range(dy):
            D[:, i : 3 * dy : dy, :, i] = S.transpose(1, 0, 2)
            D[np.arange(K), 3 * dy + i, self.kk, i] = 1.0
        by_T = (self.drift(T, 1) + self.S(T, 1) @ U).transpose(1, 0, 2).reshape(K, 3 * dy)
        D_T = np.zeros((K, self.n_v, 1))
        D_T[:, : 3 * dy, 0] = by_T
        return np.concatenate([D.reshape(K, self.n_v, N * dy), D_T], axis=2)

    def curvature(self, x: np.ndarray, G: np.ndarray) -> np.ndarray:
        """(n, n): Σ_k Σ_i G[k, i] ∇²v_{k,i}(x), the states' own second derivatives weighted by
        ``G (N+1, n_v)`` (a Lagrangian's gradient by each node's variables): v is linear in U,
        so only the (U, T) and (T, T) blocks."""
        U, T = self.split(x)
        N, dy = self.N, self.dy
        Gs = G[:, : 3 * dy].reshape(N + 1, 3, dy).transpose(1, 0, 2)  # (3, N+1, dy)
        H = np.zeros((self.n, self.n))
        cross = np.einsum("ckj,cki->ji", self.S(T, 1), Gs).ravel()
        H[:-1, -1] = H[-1, :-1] = cross
        H[-1, -1] = float(np.sum(Gs * (self.drift(T, 2) + self.S(T, 2) @ U)))
        return H

    def objective(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """f, ∇f ``(n,)`` and ∇²f ``(n, n)``: T / T_ref + c (T / N) Σ_k u_kᵀ M u_k."""
        U, T = self.split(x)
        N, c = self.N, self.c_reg
        MU = U @ self.M
        q = float(np.sum(MU * U))
        grad = np.append(2 * c * T / N * MU.ravel(), 1 / self.T_ref + c / N * q)
        H = np.zeros((self.n, self.n))
        H[:-1, :-1] = np.kron(np.eye(N), 2 * c * T / N * self.M)
        H[:-1, -1] = H[-1, :-1] = 2 * c / N * MU.ravel()
        return T / self.T_ref + c * T / N * q, grad, H

    def pose_step(self, x: np.ndarray, d: np.ndarray) -> float:
        """The largest change of a node's pose coordinate (rad or m) plus |ΔT| (s) of step d."""
        return float(np.max(np.abs(self.states(x + d)[0] - self.states(x)[0]))) + abs(d[-1])


@dataclass
class _Point:
    """An iterate with its node rows ``g`` (node-major) and their Jacobian by each node's
    variables ``J (N+1, n_rows, n_v)``."""

    x: np.ndarray
    states: np.ndarray  # (3, N+1, dy)
    V: np.ndarray  # (n_v, N+1)
    g: np.ndarray
    J: np.ndarray


class _Sqp:
    """One request's pieces of the SQP (this call's own CasADi buffers)."""

    def __init__(self, nlp: Nlp, p: np.ndarray, ts: TimeScaled) -> None:
        self.nlp, self.p, self.ts = nlp, p, ts
        n_dyn = 3 * ts.dy * ts.N
        self.lo, self.hi = nlp.lbg[n_dyn:], nlp.ubg[n_dyn:]
        self.jac, self.hess = Buffered(nlp.node_jac), Buffered(nlp.node_hess)
        self.n_rows = nlp.n_rows

    def at(self, x: np.ndarray) -> _Point | None:
        ts = self.ts
        states = ts.states(x)
        V = ts.node_inputs(states, x)
        R, J = self.jac(V, self.p)
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(J))):
            return None
        J = J.reshape(self.n_rows, ts.N + 1, ts.n_v).transpose(1, 0, 2)
        return _Point(x, states, V, R.T.ravel(), J)

    def bounds(self, pt: _Point) -> StepRows:
        return StepRows(pt.g, self.lo, self.hi, T_STEP * pt.x[-1], self.nlp.extra.get("time_qp"))

    def move(self, pt: _Point, d: np.ndarray) -> _Point | None:
        """The iterate at x + d, d halved while its poses leave the IK's reach."""
        for _ in range(HALVINGS):
            new = self.at(pt.x + d)
            if new is not None:
                return new
            d = d / 2
        return None

    def hessian(
        self, pt: _Point, D: np.ndarray, lam: dict[int, float], nu: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The Lagrangian's Hessian by x at ``pt`` with the rows' multipliers ``lam`` and the
        goal's ``nu``; and ∇f."""
        ts, K = self.ts, self.ts.N + 1
        _, grad, H = ts.objective(pt.x)
        mu = np.zeros((K, self.n_rows))
        if lam:
            rows = np.fromiter(lam, dtype=int)
            mu[rows // self.n_rows, rows % self.n_rows] = np.fromiter(lam.values(), dtype=float)
        Hn = self.hess(pt.V, self.p, mu.T)[0].reshape(ts.n_v, K, ts.n_v).transpose(1, 0, 2)
        H = H + np.einsum("kvn,kvw,kwm->nm", D, Hn, D, optimize=True)
        G = np.einsum("krv,kr->kv", pt.J, mu)
        G[-1, : 3 * ts.dy] += nu
        return H + ts.curvature(pt.x, G), grad


def time_sqp(
    nlp: Nlp,
    p: np.ndarray,
    y_start: np.ndarray,
    y_goal: np.ndarray,
    w0: np.ndarray,
    deadline: float,
    warm: TimeWarm | None = None,
) -> Solution[TimeWarm] | None:
    """``min_time`` (jerk controls) by the SQP of this module, from ``warm`` where given, else
    from the NLP's warm start ``w0`` (its jerks and T); None for Ipopt to decide."""
    if nlp.node_jac is None or nlp.node_hess is None:
        return None
    ts = TimeScaled.of(nlp, p, y_start, y_goal)
    run = _Sqp(nlp, p, ts)
    N, dy = ts.N, ts.dy
    t0 = time.perf_counter()
    if warm is not None:
        x, active, lam, nu = warm.x, dict(warm.active), dict(warm.lam), warm.nu
    else:
        n_Y = 3 * dy * (N + 1)
        x, active, lam, nu = w0[n_Y : n_Y + N * dy + 1].copy(), {}, {}, np.zeros(3 * dy)
    pt = run.at(x)
    took = time.perf_counter() - t0
    for it in range(1, TIME_SQP_ITERATIONS + 1):
        t0 = time.perf_counter()
        if pt is None or t0 + 2 * took > deadline:
            return None
        D = ts.jacobian(pt.x)
        A_all = np.matmul(pt.J, D).reshape(-1, ts.n)  # every node row by x, node-major
        goal = (D[-1, : 3 * dy, :], -(pt.states[:, -1, :] - ts.goal).ravel())
        H, grad = run.hessian(pt, D, lam, nu)
        try:
            out = step_qp(run.bounds(pt), H, grad, A_all, goal, active, deadline)
        except np.linalg.LinAlgError:
            return None
        if out is None:
            return None
        d, nu, rows, lam_rows = out
        node_row = rows < len(pt.g)  # not the trust region's row
        lam = dict(zip(rows[node_row].tolist(), lam_rows[node_row].tolist(), strict=True))
        feasible = not np.any((pt.g < run.lo) | (pt.g > run.hi))
        at_goal = np.abs(goal[1]).max() <= ACTIVE_SET_TOL
        if feasible and at_goal and ts.pose_step(pt.x, d) <= ACTIVE_SET_TOL:
            return _solution(nlp, p, ts, pt, it, TimeWarm(pt.x, dict(active), lam, nu))
        T = pt.x[-1]  # the QP bounds |ΔT| by T_STEP T; T's own bounds here
        d[-1] = np.clip(T + d[-1], *T_BOUNDS) - T
        pt = run.move(pt, d)
        took = time.perf_counter() - t0
    return None


def _solution(
    nlp: Nlp, p: np.ndarray, ts: TimeScaled, pt: _Point, it: int, warm: TimeWarm
) -> Solution[TimeWarm]:
    U, T = ts.split(pt.x)
    Y = pt.states.transpose(1, 0, 2).reshape(ts.N + 1, 3 * ts.dy)
    w = pack(nlp, Y, U, T)
    f = float(nlp.derivatives["grad_f"](w, p)[0])  # the NLP's own objective
    return Solution(w, f, it, warm)
