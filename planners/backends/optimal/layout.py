"""The ``optimal`` NLP as data: the built problem (:class:`Nlp`), its parameter vector's layout and
values for one request, the variables' bounds, and the variable vector from node states (the
warm start, the active set)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...geometry import edge_lines
from ...limits import Limits
from ...metrics import trajectory_torques
from ...planning import PlanningProblem
from ...statics import equilibrium_basis
from ...trajectory import map_euler_motion
from ..kit import INF, MIN_T

T_BOUNDS = (MIN_T, 60.0)  # s, min_time


class Layout:
    """Offsets of the parameter vector."""

    def __init__(self, m: int, d: int, dy: int) -> None:
        sizes = {
            "x0": d,
            "B": d * dy,
            "feet": 3 * m,
            "A_pinv": 18 * m,
            "Nmat": 3 * m * (3 * m - 6),
            "edges": 3 * m,
            "qmin": 3 * m,
            "qmax": 3 * m,
            "v": 3,
            "a": 3,
            "j": 3,
            "tq": 3,
            "stall": 3,
            "w0": 3,
            "floor": 1,
            "m_min": 1,
            "mu": 1,
            "q_margin": 1,
            "T": 1,
            "T_ref": 1,
            "J_ref": 1,
            "E_ref": 1,
            "weights": d,
        }
        self.slices: dict[str, slice] = {}
        k = 0
        for name, n in sizes.items():
            self.slices[name] = slice(k, k + n)
            k += n
        self.size = k

    def get(self, p: Any, name: str) -> Any:
        s = self.slices[name]
        return p[s.start : s.stop]


@dataclass
class Nlp:
    """One built NLP: its symbolic problem, the solver over it, and what reading it needs."""

    problem: dict[str, Any]  # {"x", "p", "f", "g"}: what a solver is built from
    labels: list[str]  # one per constraint row
    lbg: np.ndarray
    ubg: np.ndarray
    n_y: int  # d' (dimension of y)
    n_z: int  # internal-force coordinates per node (0 unless min_energy)
    N: int
    free_time: bool
    energy_fn: Any  # (w, p) → ∫ Σ τ² dt
    layout: Layout
    order: int = 3  # 3: jerk controls, state (y, ẏ, ÿ); 2: acceleration controls, (y, ẏ)
    # the active set's (min_jerk, min_energy): (w, p) → (g, f), every row and the objective;
    # (V (n_v, N+1), p) → node rows (n_rows, N+1) [, τ (3m, N+1), ∂τ/∂v (3m, n_v (N+1))];
    # (v (n_v,), p, μ (n_rows,)) → (∂rows/∂v)ᵀ μ (n_v,) at one node
    g_fn: Any = None
    node_values: Any = None
    node_vjp: Any = None
    # min_time's SQP (jerk controls, :mod:`.timed`): (V, p) → (node rows (n_rows, N+1),
    # ∂rows/∂v (n_rows, n_v (N+1))); (V, p, μ (n_rows, N+1)) → the node Hessians of μᵀ rows
    # (n_v, n_v (N+1)); dense, over Ipopt's node derivatives (SX, or their compiled code)
    node_jac: Any = None
    node_hess: Any = None
    # the SX functions of one node behind node_values and node_vjp (:mod:`.codegen` compiles them)
    node_sx: dict[str, Any] = field(default_factory=dict)
    code: dict[str, str] = field(default_factory=dict)  # the node functions: vm or compiled
    n_rows: int = 0  # constraint rows per node
    solver: Any = None  # set by solvers.attach
    warm_solver: Any = None  # Ipopt started from a primal-dual point (a later round)
    stop: Any = None  # the iteration callback that ends a solve at the deadline
    build_s: float = 0.0  # s: transcription and solver set-up (set by backend.nlp_for)
    nbytes: int = 0  # estimated memory held (set by the cache)
    derivatives: dict[str, Any] = field(default_factory=dict)  # grad_f, jac_g, hess_lag
    extra: dict[str, Any] = field(default_factory=dict)


def _finite(a: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(a), a, INF)


def params(
    problem: PlanningProblem,
    nlp: Nlp,
    x0: np.ndarray,
    B: np.ndarray,
    y_goal: np.ndarray,
    T_ref: float,
    scale: dict[str, float],
    extra: dict[str, float],
) -> np.ndarray:
    """The parameter vector for this request (layout of :class:`Layout`; CasADi reshapes
    column-major)."""
    lim: Limits = problem.limits
    stance = problem.stance
    idx = stance.leg_index
    feet = stance.feet_world
    _, A_pinv, Nmat = equilibrium_basis(feet)
    e = np.array(edge_lines(stance.hull()))
    e = np.vstack([e, np.repeat(e[-1:], stance.n - len(e), axis=0)])[: stance.n]
    d = len(x0)
    ell = float(np.mean(np.linalg.norm(feet - feet.mean(axis=0), axis=1)))
    weights = np.array([1.0, 1.0, 1.0, 1.0 / ell, 1.0 / ell, 1.0 / ell])[:d]
    dx = B @ y_goal  # x1 − x0
    J_ref = max(720.0 * float(np.sum((weights * dx) ** 2)) / T_ref**5, 1e-9)
    E_ref = _energy_scale(problem, T_ref) if nlp.n_z else 1.0  # only min_energy has it
    vals = {
        "x0": x0,
        "B": B.flatten(order="F"),
        "feet": feet.ravel(),
        "A_pinv": A_pinv.flatten(order="F"),
        "Nmat": Nmat.flatten(order="F"),
        "edges": e.flatten(order="F"),
        "qmin": lim.q_min[idx].ravel(),
        "qmax": lim.q_max[idx].ravel(),
        "v": _finite(lim.velocity) * scale["velocity"],
        "a": _finite(lim.acceleration) * scale["acceleration"],
        "j": _finite(lim.jerk) * scale["jerk"],
        "tq": _finite(lim.torque) * scale["torque"],
        "stall": _finite(lim.tau_stall) * scale["torque_speed"],
        "w0": _finite(lim.omega_no_load),
        "floor": lim.manipulability_floor * extra["floor"],
        "m_min": lim.min_stability_margin + extra["stability"],
        "mu": lim.friction * extra["friction"] * (1.0 - 1e-3),
        "q_margin": extra["q_margin"],
        "T": T_ref,
        "T_ref": T_ref,
        "J_ref": J_ref,
        "E_ref": E_ref,
        "weights": weights,
    }
    out = np.empty(nlp.layout.size)
    for name, sl in nlp.layout.slices.items():
        out[sl] = np.asarray(vals[name], dtype=float).ravel()
    return out


def _energy_scale(problem: PlanningProblem, T_ref: float) -> float:
    """min_energy's scale of the copper loss: T_ref · Σ τ² of the start pose held at rest."""
    z = np.zeros((1, 3))
    st = problem.start
    rest = map_euler_motion(
        problem.robot, problem.stance, np.zeros(1), st.position[None], z, z, st.euler[None], z, z
    ).trajectory
    tau0 = trajectory_torques(problem.robot, problem.stance, rest)
    return max(T_ref * float(np.nansum(tau0**2)), 1e-9)


def var_bounds(nlp: Nlp, y_start: np.ndarray, y_goal: np.ndarray) -> tuple[np.ndarray, ...]:
    """Start state ``y_start (3 dy,)`` = (y, ẏ, ÿ) and the goal at rest fixed. Acceleration
    controls run only on the straight path, which starts at rest: their state is (y, ẏ)."""
    dy, N, o = nlp.n_y, nlp.N, nlp.order
    n_Y = o * dy * (N + 1)
    n = n_Y + dy * N + (1 if nlp.free_time else 0) + nlp.n_z * (N + 1)
    lbx, ubx = np.full(n, -np.inf), np.full(n, np.inf)
    lbx[: o * dy] = ubx[: o * dy] = y_start[: o * dy]
    end = np.concatenate([y_goal, np.zeros((o - 1) * dy)])
    lbx[n_Y - o * dy : n_Y] = ubx[n_Y - o * dy : n_Y] = end
    if nlp.free_time:
        lbx[n_Y + dy * N], ubx[n_Y + dy * N] = T_BOUNDS
    return lbx, ubx


def warm_start(nlp: Nlp, y_start: np.ndarray, y_goal: np.ndarray, T: float) -> np.ndarray:
    """The general quintic from the start state to the goal at rest in T, at the nodes."""
    from ..quintic import general_quintic

    dy, N = nlp.n_y, nlp.N
    t = np.linspace(0.0, T, N + 1)
    y, yd, ydd = general_quintic(
        y_start[:dy], y_start[dy : 2 * dy], y_start[2 * dy :], y_goal, T, t
    )
    if nlp.order == 3:
        Y = np.concatenate([y, yd, ydd], axis=1)  # (N+1, 3dy): vec of the (3dy, N+1) matrix
        U = np.diff(ydd, axis=0) / (T / N)
    else:
        Y = np.concatenate([y, yd], axis=1)
        U = np.diff(yd, axis=0) / (T / N)  # each interval's mean acceleration
    return pack(nlp, Y, U, T)


def pack(
    nlp: Nlp, Y: np.ndarray, U: np.ndarray, T: float, Z: np.ndarray | None = None
) -> np.ndarray:
    """The NLP's variables w from the node states ``Y (N+1, order·dy)`` (rows: y, ẏ[, ÿ]), the
    controls ``U (N, dy)`` and the internal forces ``Z (N+1, nz)`` (default zero): vec Y,
    vec U, [T], [Z by node]."""
    parts = [Y.ravel(), U.ravel()] + ([np.array([T])] if nlp.free_time else [])
    parts += [np.zeros(nlp.n_z * (nlp.N + 1)) if Z is None else np.asarray(Z).ravel()]
    return np.concatenate(parts)
