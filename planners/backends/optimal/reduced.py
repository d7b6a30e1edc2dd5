"""The algebra of the active-set SQP (:mod:`.active`): the NLP with its states eliminated
(:class:`Reduced`), the QP's objective in the jerks U and the internal forces Z
(:func:`objective`: Newton for min_jerk's quadratic, Gauss–Newton for min_energy's sum of
squares), its KKT step with Z's block-diagonal Hessian eliminated node by node
(:func:`kkt_step`), Anderson acceleration of the iteration (:class:`Anderson`) and the
working set's independence test (:func:`independent`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from .derivatives import quadrature
from .layout import Nlp
from .transcription import REG_ENERGY

ANDERSON_MEMORY = 3  # steps the acceleration combines (2 to 8 did about the same on the bench case)


@dataclass(frozen=True)
class Reduced:
    """One request's NLP with its states eliminated: node states = drift + S U."""

    N: int
    dy: int
    nz: int  # internal-force coordinates per node (0: min_jerk)
    h: float  # s, the interval
    S: np.ndarray  # (3, N+1, N): node state (y, ẏ, ÿ) per unit jerk in each interval
    drift: np.ndarray  # (3, N+1, dy): the node states at zero jerk
    goal: np.ndarray  # (3, dy): the goal state at rest less the drift's
    H_jerk: np.ndarray  # (dy, dy): ∂²f/∂u_k² of the jerk cost, per interval
    c: np.ndarray  # (N+1,): the weight of ‖τ_k‖² in f (min_energy)
    kk: np.ndarray  # (N+1,) int: the interval whose jerk node k reads (the last: the last)

    @classmethod
    def of(
        cls, nlp: Nlp, p: np.ndarray, y_start: np.ndarray, y_goal: np.ndarray, T: float
    ) -> Reduced:
        dy, N, lay = nlp.n_y, nlp.N, nlp.layout
        h = T / N
        s0 = y_start.reshape(3, dy)  # rows y, ẏ, ÿ
        k = np.arange(N + 1)[:, None]  # node
        j = np.arange(N)[None, :]  # interval
        tau = (k - 1 - j) * h  # time from the end of interval j to node k
        S = np.stack(
            [h**3 / 6 + tau * h**2 / 2 + tau**2 * h / 2, h**2 / 2 + tau * h, np.full_like(tau, h)]
        ) * (k > j)
        tk = k * h
        drift = np.stack(
            [
                s0[0] + tk * s0[1] + tk**2 / 2 * s0[2],
                s0[1] + tk * s0[2],
                np.broadcast_to(s0[2], (N + 1, dy)),
            ]
        )
        goal = np.stack([y_goal, np.zeros(dy), np.zeros(dy)]) - drift[:, -1, :]
        B = p[lay.slices["B"]].reshape(dy, -1).T  # (d, dy); stored column-major
        M = B.T @ np.diag(p[lay.slices["weights"]] ** 2) @ B
        J_ref = float(p[lay.slices["J_ref"]][0])
        energy = nlp.n_z > 0
        w_jerk = (REG_ENERGY if energy else 1.0) * h / J_ref
        c = h * quadrature(3, N) / float(p[lay.slices["E_ref"]][0]) if energy else np.zeros(N + 1)
        kk = np.minimum(np.arange(N + 1), N - 1)
        return cls(N, dy, nlp.n_z, h, S, drift, goal, 2 * w_jerk * M, c, kk)

    @cached_property
    def H_jerk_u(self) -> np.ndarray:
        """(N dy, N dy): the jerk cost's Hessian in U (block-diagonal)."""
        return np.kron(np.eye(self.N), self.H_jerk)

    @cached_property
    def S_node(self) -> np.ndarray:
        """(N+1, 3, N): S by node first."""
        return self.S.transpose(1, 0, 2)

    @property
    def n_u(self) -> int:
        return self.N * self.dy

    def states(self, u: np.ndarray) -> np.ndarray:
        """(3, N+1, dy): the node states of the jerks ``u (N, dy)``."""
        return self.drift + self.S @ u

    def node_inputs(self, states: np.ndarray, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(n_v, N+1): each node's variables v = (y, ẏ, ÿ, u, z) as columns."""
        N, dy = self.N, self.dy
        zs = z if self.nz else np.zeros((N + 1, 1))  # min_jerk's node has one unused input
        Y = states.transpose(1, 0, 2).reshape(N + 1, 3 * dy)
        return np.concatenate([Y, u[self.kk], zs], axis=1).T

    def by_x(self, J: np.ndarray, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradients ``J (r, n_v)`` of quantities at nodes ``node (r,)`` by their node's
        variables, carried to U and Z: ``(A_u (r, N dy), A_z (r, nz))`` (A_z: at its node)."""
        r, dy = len(J), self.dy
        Js = J[:, : 3 * dy].reshape(r, 3, dy).transpose(0, 2, 1)  # (r, dy, [y ẏ ÿ])
        if r % (self.N + 1) == 0 and np.array_equal(
            node, np.repeat(np.arange(self.N + 1), r // (self.N + 1))
        ):
            # the same rows at every node (the torques): one product per node
            K, t = self.N + 1, r // (self.N + 1)
            A_u = np.matmul(Js.reshape(K, t * dy, 3), self.S_node).reshape(r, dy, self.N)
        else:
            A_u = np.matmul(Js, self.S_node[node])  # (r, dy, N)
        A_u = np.ascontiguousarray(A_u.transpose(0, 2, 1))  # (r, N, dy)
        A_u[np.arange(r), self.kk[node], :] += J[:, 3 * dy : 4 * dy]
        return A_u.reshape(r, self.n_u), J[:, 4 * dy : 4 * dy + self.nz]

    def pose_step(self, du: np.ndarray) -> float:
        """The largest |Δy| + h |Δẏ| + h² |Δÿ| over nodes and coordinates of a jerk step."""
        ds = np.abs(self.S @ du)  # (3, N+1, dy)
        return float(np.max(ds[0] + self.h * ds[1] + self.h**2 * ds[2]))


@dataclass
class Quadratic:
    """The QP's objective in (U, Z): f, its gradient and its (Gauss–)Newton Hessian. Z's
    columns are node-major (node k's at k nz … (k+1) nz); its block is block-diagonal."""

    f: float
    g_u: np.ndarray  # (N dy,)
    g_z: np.ndarray  # ((N+1) nz,)
    H_uu: np.ndarray  # (N dy, N dy)
    H_uz: np.ndarray  # (N dy, (N+1) nz)
    H_zz: np.ndarray  # (N+1, nz, nz): the diagonal blocks


def objective(red: Reduced, u: np.ndarray, tau: Any, J_tau: Any) -> Quadratic:
    """The jerk cost, and with min_energy the copper loss Σ c_k ‖τ_k‖² linearised in τ:
    ``tau (3m, N+1)``, ``J_tau (3m, N+1, n_v)`` (its Jacobian by each node's variables)."""
    nz, K = red.nz, red.N + 1
    Hu = u @ red.H_jerk  # (N, dy); H_jerk symmetric
    f = 0.5 * float(np.sum(Hu * u))
    H_uu = red.H_jerk_u  # cached: never written in place (the torques' part adds a new array)
    g_u = Hu.ravel()
    if tau is None:  # the jerk cost alone
        empty = np.zeros((red.n_u, 0))
        return Quadratic(f, g_u, np.zeros(0), H_uu, empty, np.zeros((K, 0, 0)))
    n_tau = tau.shape[0]
    node = np.repeat(np.arange(K), n_tau)  # rows in node order
    A_u, A_z = red.by_x(J_tau.transpose(1, 0, 2).reshape(K * n_tau, -1), node)
    t = tau.T.ravel()
    cw = 2 * red.c[node]  # ∂²f/∂τ² per row
    f += 0.5 * float(np.sum(cw * t * t))
    g_u = g_u + A_u.T @ (cw * t)
    H_uu = H_uu + (A_u.T * cw) @ A_u
    A_zw = (A_z * cw[:, None]).reshape(K, n_tau, nz)
    A_z3 = A_z.reshape(K, n_tau, nz)
    g_z = np.matmul(A_zw.transpose(0, 2, 1), t.reshape(K, n_tau, 1)).ravel()
    H_uz = np.matmul(A_u.reshape(K, n_tau, -1).transpose(0, 2, 1), A_zw)  # (K, N dy, nz)
    H_zz = np.matmul(A_z3.transpose(0, 2, 1), A_zw)
    return Quadratic(f, g_u, g_z, H_uu, H_uz.transpose(1, 0, 2).reshape(red.n_u, -1), H_zz)


def kkt_step(
    q: Quadratic, A_u: np.ndarray, A_z: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The QP's step: min ½ dᵀ H d + gᵀ d subject to A d = b, for d = (du, dz) with
    ``A_u (m, N dy)``, ``A_z (m, (N+1) nz)``: ``(du, dz, λ (m,))`` with H d + g + Aᵀ λ = 0.
    The Z block is eliminated node by node (a Schur complement). Raises LinAlgError where
    the system is singular."""
    m, n = len(b), len(q.g_u)
    K, nz = q.H_zz.shape[0], q.H_zz.shape[1]
    if not nz:
        KKT = np.block([[q.H_uu, A_u.T], [A_u, np.zeros((m, m))]])
        sol = np.linalg.solve(KKT, np.concatenate([-q.g_u, b]))
        return sol[:n], np.zeros(0), sol[n:]
    Li = np.linalg.inv(q.H_zz)  # (K, nz, nz)

    def times_Li(M: np.ndarray) -> np.ndarray:  # (r, K nz) → M diag(Li), blockwise
        r = len(M)
        return (
            np.matmul(M.reshape(r, K, nz).transpose(1, 0, 2), Li)
            .transpose(1, 0, 2)
            .reshape(r, K * nz)
        )

    X, Y = times_Li(q.H_uz), times_Li(A_z)  # H_uz H_zz⁻¹, A_z H_zz⁻¹
    H_r = q.H_uu - X @ q.H_uz.T
    A_r = A_u - Y @ q.H_uz.T
    KKT = np.block([[H_r, A_r.T], [A_r, -Y @ A_z.T]])
    sol = np.linalg.solve(KKT, np.concatenate([-q.g_u + X @ q.g_z, b + Y @ q.g_z]))
    du, lam = sol[:n], sol[n:]
    rest = -q.g_z - q.H_uz.T @ du - A_z.T @ lam  # ((N+1) nz,)
    return du, np.matmul(Li, rest.reshape(K, nz, 1)).ravel(), lam


class Anderson:
    """Anderson acceleration of the fixed-point iteration x ← x + f(x) (f: the QP's step)."""

    def __init__(self, memory: int = ANDERSON_MEMORY) -> None:
        self.memory = memory
        self.X: list[np.ndarray] = []
        self.F: list[np.ndarray] = []

    def clear(self) -> None:
        self.X.clear()
        self.F.clear()

    def step(self, x: np.ndarray, f: np.ndarray) -> np.ndarray:
        self.X.append(x)
        self.F.append(f)
        if len(self.X) > self.memory + 1:
            self.X.pop(0)
            self.F.pop(0)
        if len(self.X) == 1:
            return x + f
        dX = np.diff(np.array(self.X), axis=0).T
        dF = np.diff(np.array(self.F), axis=0).T
        gamma = np.linalg.lstsq(dF, f, rcond=None)[0]
        return x + f - (dX + dF) @ gamma


def independent(A_fixed: np.ndarray, A_rows: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Which rows of ``A_rows (r, n)``, taken in order, are linearly independent of
    ``A_fixed (f, n)`` (full row rank) and of the rows kept before them: (r,) bool, by
    Gram–Schmidt (twice, for orthogonality in floating point). Where one QR of all the rows
    finds each row's part outside the rows before it well above ``rtol`` of its norm, they are
    all kept without the loop."""
    f, r = len(A_fixed), len(A_rows)
    if r and r + f <= A_rows.shape[1]:
        R = np.linalg.qr(np.vstack([A_fixed, A_rows]).T, mode="r")
        norms = np.linalg.norm(A_rows, axis=1)
        if np.all(np.abs(np.diag(R)[f:]) > 1e3 * rtol * norms):
            return np.ones(r, dtype=bool)
    Q = np.linalg.qr(A_fixed.T)[0].T  # (f, n) orthonormal rows spanning A_fixed
    keep = np.zeros(len(A_rows), dtype=bool)
    for i, a in enumerate(A_rows):
        r = a - Q.T @ (Q @ a)
        r = r - Q.T @ (Q @ r)
        nr = float(np.linalg.norm(r))
        if nr > rtol * float(np.linalg.norm(a)):
            keep[i] = True
            Q = np.vstack([Q, r / nr])
    return keep
