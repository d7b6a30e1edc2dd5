"""The active-set SQP of the ``optimal`` NLP for ``min_jerk`` and ``min_energy`` (``options.solver``
``auto``), before Ipopt: :func:`active_set`.

With the states eliminated (the triple integrator is exact: the node states are the start's
drift plus S U), the NLP is a minimum over the jerks U (N, dy) and, for ``min_energy``, the
internal forces Z (N+1, nz), with the goal state linear in U and the node rows nonlinear:

- ``min_jerk``: f = Σ_k h u_kᵀ M u_k / J_ref (M = Bᵀ W² B), a convex quadratic: each step is a
  Newton step;
- ``min_energy``: 1e-3 of that plus Σ_k c_k ‖τ_k‖² (c_k = h wq_k / E_ref: the copper loss's
  trapezoid), a sum of squares: each step is Gauss–Newton, with the Hessian 2 Σ_k c_k A_kᵀ A_k
  of the torques' linearisation A_k. It leaves out the torques' own curvature (and every
  row's), which makes convergence linear near the optimum, not the point it converges to.

Each iteration solves the equality-constrained QP of the goal and the working set, whose rows
are held ``ACTIVE_SET_BACKOFF`` inside their bound by their linearisation (each row's gradient
from its node's Jacobian): violated rows join (the most violated of each node, most violated
first), rows whose multiplier has the wrong sign leave. The QP's gradient is f's own, so a
fixed point (feasible, multipliers of the right sign, no step) satisfies the NLP's KKT
conditions with its active bounds moved in by the back-off, as an interior point's answer lies
inside them (the verifier's rule |value| ≤ limit has no tolerance). The internal forces enter
their own node's torques and rows only: their block of the Hessian is block-diagonal and is
eliminated node by node (a Schur complement), so each step is one dense solve in U and the
working set's multipliers (:mod:`.reduced`).

While the working set stays the same, the steps are a fixed-point iteration, accelerated by
Anderson mixing of the last few (Gauss–Newton's linear rate becomes a handful of steps); a new
working set starts it afresh. The first iterate is at rest (zero jerk and internal forces) or,
where the start's drift leaves the IK's reach (a moving start), the minimum-jerk motion to the
goal; a later tightening round starts from the last round's answer and working set
(:class:`WarmStart`). A step into poses out of reach is halved. Ipopt decides where the working
set keeps changing (cycling: ``ACTIVE_SET_CHANGES``), where the iterations run out, or where a
step is singular; the next iteration is not begun where it would end past the deadline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from .buffered import Buffered
from .layout import Nlp, pack
from .reduced import Anderson, Reduced, independent, kkt_step, objective

ACTIVE_SET_ITERATIONS = 30  # before Ipopt takes over
ACTIVE_SET_CHANGES = 15  # changes of the working set (its first included), before Ipopt takes over
ACTIVE_SET_TOL = 1e-8  # rad or m: the last step's largest pose change at a node, at convergence
ACTIVE_SET_BACKOFF = 1e-7  # the active rows' distance inside their bound (rows are scaled to ±1)
HALVINGS = 20  # of a step whose poses leave the IK's reach, before Ipopt takes over
W = TypeVar("W")


def _rows_qp(
    red: Reduced,
    node_vjp: Buffered,
    V: np.ndarray,
    p: np.ndarray,
    rows: np.ndarray,
    n_rows: int,
) -> tuple[np.ndarray, np.ndarray]:
    """The gradients of node rows ``rows`` (indices into the node rows, node-major) by U and Z:
    ``(A_u (r, N dy), A_z (r, (N+1) nz))``, from each row's gradient by its node's variables."""
    J = np.zeros((len(rows), V.shape[0]))
    node = rows // n_rows
    seed = np.zeros(n_rows)
    for i, (k, r) in enumerate(zip(node.tolist(), (rows % n_rows).tolist(), strict=True)):
        seed[r] = 1.0
        J[i] = node_vjp(V[:, k], p, seed)[0].ravel()
        seed[r] = 0.0
    A_u, A_zk = red.by_x(J, node)
    A_z = np.zeros((len(rows), red.N + 1, red.nz))
    A_z[np.arange(len(rows)), node] = A_zk
    return A_u, A_z.reshape(len(rows), (red.N + 1) * red.nz)


@dataclass
class WarmStart:
    """Where a solve of the same structure ended (its jerks, internal forces and working set),
    for the next tightening round, whose limits barely moved."""

    u: np.ndarray  # (N, dy)
    z: np.ndarray  # (N+1, nz)
    active: dict[int, tuple[float, bool]]  # node row → (its target, at its upper bound)


@dataclass(frozen=True)
class Solution(Generic[W]):
    """A fast solver's KKT point of the NLP, and where its next round starts (``W``: this
    module's :class:`WarmStart`, or :class:`.timed.TimeWarm`)."""

    w: np.ndarray  # the NLP's variables
    f: float  # its objective (the NLP's own function)
    iterations: int
    warm: W


@dataclass
class _Point:
    """An iterate with its node values: the node rows ``g`` (node-major) and, for min_energy,
    τ ``(3m, N+1)`` and ∂τ/∂v ``(3m, N+1, n_v)``."""

    u: np.ndarray
    z: np.ndarray
    states: np.ndarray  # (3, N+1, dy)
    V: np.ndarray  # (n_v, N+1)
    g: np.ndarray
    tau: np.ndarray | None
    J_tau: np.ndarray | None

    @property
    def x(self) -> np.ndarray:
        return np.concatenate([self.u.ravel(), self.z.ravel()])


class _Iteration:
    """One request's pieces of the active-set SQP (this call's own CasADi buffers)."""

    def __init__(self, nlp: Nlp, p: np.ndarray, red: Reduced) -> None:
        self.nlp, self.p, self.red = nlp, p, red
        N, dy, nz = red.N, red.dy, red.nz
        self.A_goal = np.einsum("lj,cd->lcjd", red.S[:, -1, :], np.eye(dy)).reshape(3 * dy, -1)
        self.goal_x = np.hstack([self.A_goal, np.zeros((3 * dy, (N + 1) * nz))])  # by (U, Z)
        n_dyn = 3 * dy * N
        self.lo, self.hi = nlp.lbg[n_dyn:], nlp.ubg[n_dyn:]
        self.values, self.node_vjp = Buffered(nlp.node_values), Buffered(nlp.node_vjp)

    def at(self, u: np.ndarray, z: np.ndarray) -> _Point | None:
        """The iterate (u, z) evaluated; None where a node's pose is out of the IK's reach."""
        red = self.red
        states = red.states(u)
        V = red.node_inputs(states, u, z)
        g_nodes, *tau = self.values(V, self.p)
        if not (np.all(np.isfinite(g_nodes)) and all(np.all(np.isfinite(a)) for a in tau)):
            return None
        if not red.nz:
            return _Point(u, z, states, V, g_nodes.T.ravel(), None, None)
        J_tau = tau[1].reshape(tau[0].shape[0], red.N + 1, -1)
        return _Point(u, z, states, V, g_nodes.T.ravel(), tau[0], J_tau)

    def start(self, warm: WarmStart | None) -> _Point | None:
        """The first iterate: the warm start's, else at rest (zero jerk and forces), else where
        the start's drift leaves the IK's reach (a moving start) the minimum-jerk motion to the
        goal (min_jerk's relaxation, one solve)."""
        red = self.red
        if warm is not None:
            return self.at(warm.u, warm.z)
        u, z = np.zeros((red.N, red.dy)), np.zeros((red.N + 1, red.nz))
        pt = self.at(u, z)
        if pt is None:
            jerk = objective(red, u, None, None)
            goal = red.goal.ravel()
            du = kkt_step(jerk, self.A_goal, np.zeros((len(goal), 0)), goal)[0]
            pt = self.at(du.reshape(red.N, red.dy), z)
        return pt

    def qp(
        self, pt: _Point, active: dict[int, tuple[float, bool]]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The QP at ``pt`` over the goal and the working set, whose rows dependent on the goal
        and the rows before them leave it (at the start node only u_0 moves the rows, at the
        last the goal fixes the state): (rows, du, dz, λ of the rows). Raises LinAlgError."""
        red = self.red
        q = objective(red, pt.u, pt.tau, pt.J_tau)
        rows = np.array(list(active), dtype=int)  # in the order they joined
        A_u, A_z = _rows_qp(red, self.node_vjp, pt.V, self.p, rows, self.nlp.n_rows)
        keep = independent(self.goal_x, np.hstack([A_u, A_z]))
        for i in rows[~keep].tolist():
            del active[i]
        rows, A_u, A_z = rows[keep], A_u[keep], A_z[keep]
        targets = np.array([active[i][0] for i in rows.tolist()])
        b_goal = (red.goal - np.einsum("lj,jc->lc", red.S[:, -1, :], pt.u)).ravel()
        A_u = np.vstack([self.A_goal, A_u])
        A_z = np.vstack([np.zeros((len(b_goal), A_z.shape[1])), A_z])
        du, dz, lam = kkt_step(q, A_u, A_z, np.concatenate([b_goal, targets - pt.g[rows]]))
        if not (np.all(np.isfinite(du)) and np.all(np.isfinite(dz))):
            raise np.linalg.LinAlgError("a step that is not finite")
        return rows, du, dz, lam[len(b_goal) :]

    def move(self, pt: _Point, x_new: np.ndarray) -> _Point | None:
        """The iterate at ``x_new``, the step from ``pt`` halved while it leaves the IK's
        reach (at most ``HALVINGS`` times)."""
        red, x = self.red, pt.x
        for _ in range(HALVINGS):
            u, z = x_new[: red.n_u].reshape(red.N, red.dy), x_new[red.n_u :]
            new = self.at(u, z.reshape(red.N + 1, red.nz))
            if new is not None:
                return new
            x_new = (x + x_new) / 2
        return None

    def join(self, pt: _Point, active: dict[int, tuple[float, bool]]) -> None:
        """The most violated row of each node joins the working set (most violated first),
        held ``ACTIVE_SET_BACKOFF`` inside its bound."""
        g, lo, hi = pt.g, self.lo, self.hi
        excess_all = np.maximum(lo - g, g - hi)
        violated = np.flatnonzero(excess_all > 0)
        excess = excess_all[violated]
        order = np.argsort(-excess, kind="stable")
        _, first = np.unique(violated[order] // self.nlp.n_rows, return_index=True)
        for r in violated[order][np.sort(first)].tolist():
            upper = bool(g[r] > hi[r])
            active[r] = (hi[r] - ACTIVE_SET_BACKOFF if upper else lo[r] + ACTIVE_SET_BACKOFF, upper)

    def solution(self, pt: _Point, T: float, it: int, active: dict) -> Solution[WarmStart]:
        N, dy = self.red.N, self.red.dy
        Y = pt.states.transpose(1, 0, 2).reshape(N + 1, 3 * dy)
        w = pack(self.nlp, Y, pt.u, T, pt.z)
        f = float(Buffered(self.nlp.g_fn)(w, self.p)[1][0, 0])
        return Solution(w, f, it, WarmStart(pt.u, pt.z, dict(active)))


def active_set(
    nlp: Nlp,
    p: np.ndarray,
    y_start: np.ndarray,
    y_goal: np.ndarray,
    T: float,
    deadline: float,
    warm: WarmStart | None = None,
) -> Solution[WarmStart] | None:
    """``min_jerk`` or ``min_energy`` (jerk controls) by the active-set SQP of this module, from
    ``warm`` where given; None for Ipopt to decide: another objective, no convergence in
    ``ACTIVE_SET_ITERATIONS``, a working set that changed more than ``ACTIVE_SET_CHANGES``
    times (cycling), the deadline, a singular system, or a step out of the IK's reach."""
    if nlp.g_fn is None or nlp.node_values is None:
        return None
    red = Reduced.of(nlp, p, y_start, y_goal, T)
    run = _Iteration(nlp, p, red)
    active = dict(warm.active) if warm is not None else {}
    t0 = time.perf_counter()
    pt = run.start(warm)
    mix, last, changes = Anderson(), frozenset([-1]), 0
    took = time.perf_counter() - t0  # the last iteration's time (the first: the start's)
    for it in range(1, ACTIVE_SET_ITERATIONS + 1):
        t0 = time.perf_counter()
        if pt is None or t0 + took > deadline:  # the next iteration would end past it
            return None
        try:
            rows, du, dz, lam = run.qp(pt, active)
        except np.linalg.LinAlgError:
            return None  # dependent active rows: Ipopt handles degeneracy
        now = frozenset(rows.tolist())
        if now != last:  # a new working set: a new fixed-point map to accelerate
            mix.clear()
            changes += 1
        if changes > ACTIVE_SET_CHANGES:
            return None
        last = now
        step = red.pose_step(du.reshape(red.N, red.dy))
        pt = run.move(pt, mix.step(pt.x, np.concatenate([du, dz])))
        if pt is None:
            return None
        wrong = [  # λ ≥ 0 at an upper bound, ≤ 0 at a lower one
            int(i)
            for i, lam_i in zip(rows, lam, strict=True)
            if (lam_i < 0 if active[int(i)][1] else lam_i > 0)
        ]
        feasible = not np.any((pt.g < run.lo) | (pt.g > run.hi))
        exact = not red.nz and not len(rows)  # min_jerk's relaxation is one exact step
        if feasible and not wrong and (exact or step <= ACTIVE_SET_TOL):
            return run.solution(pt, T, it, active)
        for i in wrong:
            del active[i]
        run.join(pt, active)
        took = time.perf_counter() - t0
    return None
