"""The ``optimal`` back-end's NLP: variables, node rows, dynamics, objective and parameters.

x = x0 + B y with y a triple integrator (jerk controls, exact per interval) on N + 1 nodes, or
a double integrator (acceleration controls, :func:`control_order`); every joint, torque,
stability, reach and singularity row is imposed at the nodes (acceleration controls: at both
ends of each interval). Start, goal, feet, limits and T are parameters (:class:`Layout`), so
one NLP serves every request of the same structure (:mod:`.cache`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...limits import Limits
from ...planning import PlanningProblem
from ...robot import JOINT_NAMES
from . import model
from .derivatives import assemble, node_derivatives, node_selection, quadrature
from .layout import Layout, Nlp

REG_ENERGY = 1e-3  # weight of the normalised jerk cost in min_energy
REG_TIME = 1e-4  # … and in min_time
# min_time's SQP is dense in the N dy jerks (its cost grows as N³): bench_optimal_solvers had it
# 1.8× faster than Ipopt at N = 80, 5× at N = 40; above this, Ipopt alone
TIME_SQP_MAX_NODES = 100
QP_ROWS = 512  # the node rows min_time's SQP gives daqp at once (where its working set cycles)
LIMIT_FLAGS = ("jerk", "torque", "omega_no_load")  # which limits are finite: part of the structure


def casadi() -> Any:
    import casadi  # heavy: imported only by this back-end

    return casadi


def control_order(objective: str, jerk_limited: bool, dy: int) -> int:
    """The integrator's order: acceleration controls (2, the steps of a bang-bang profile, as in
    time-optimal path parameterisation) for ``min_time`` on the straight path (``dy`` = 1)
    without a jerk limit, else jerk (3). The free pose keeps jerk controls: acceleration
    controls check every interval at both ends, twice the constraint rows of 3–6 coordinates,
    too slow for a request's budget there."""
    return 2 if objective == "min_time" and not jerk_limited and dy == 1 else 3


def finite_limits(lim: Limits) -> tuple[bool, ...]:
    return tuple(bool(np.isfinite(getattr(lim, n)).any()) for n in LIMIT_FLAGS)


@dataclass
class _Rows:
    exprs: list[Any] = field(default_factory=list)
    lo: list[float] = field(default_factory=list)
    hi: list[float] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)

    def add(self, expr: Any, lb: float, ub: float, label: str) -> None:
        self.exprs.append(expr)
        self.lo.append(lb)
        self.hi.append(ub)
        self.labels.append(label)


def _node_rows(
    ca: Any,
    problem: PlanningProblem,
    d: int,
    dy: int,
    energy: bool,
    P: Layout,
    p: Any,
    s: dict[str, Any],
) -> tuple[_Rows, Any]:
    """One node's constraint rows and its joint torques τ ``(3m,)`` from its state ``s``
    (symbols y, yd, ydd, u, z): reach and singularity per leg, every joint's position, rate
    and torque limits, the static stability margin, and with ``energy`` the feet's normal
    force and friction cone."""
    robot, stance = problem.robot, problem.stance
    m, idx = stance.n, stance.leg_index
    L, hips, eta = robot.link_lengths, robot.hip_body[idx], robot.eta[idx]
    l1, l2, l3 = (float(v) for v in L)
    jerk_on, torque_on, ts_on = finite_limits(problem.limits)
    x0, B = P.get(p, "x0"), ca.reshape(P.get(p, "B"), d, dy)
    feet = ca.reshape(P.get(p, "feet"), 3, m)  # columns: feet, world
    floor, m_min, mu, q_margin = (P.get(p, n) for n in ("floor", "m_min", "mu", "q_margin"))
    x, xdd = x0 + B @ s["y"], B @ s["ydd"]
    pos = x[3:6] if d == 6 else ca.DM(problem.start.position)
    R = model.rotation(ca, x[:3])
    rows, q_legs = _Rows(), []
    for i, leg in enumerate(stance.support):
        q_i, D2, r, cos_knee = model.leg_ik(ca, R, pos, feet[:, i], hips[i], eta[i], L)
        q_legs.append(q_i)
        rows.add(D2, (l2 - l3) ** 2 * (1 + 1e-6), (l2 + l3) ** 2 * (1 - 1e-6), f"{leg} reach")
        rows.add(
            r * r * (1 - cos_knee * cos_knee) - (floor * (l1 + l2 + l3)) ** 2,
            0.0,
            ca.inf,
            f"{leg} singularity floor",
        )
    q = ca.vertcat(*q_legs)  # (3m,)
    y, yd, ydd = s["y"], s["yd"], s["ydd"]
    qd = ca.jtimes(q, y, yd)
    qdd = ca.jtimes(qd, y, yd) + ca.jtimes(qd, yd, ydd)
    om, om_d = model.body_rates(ca, R, y, yd, ydd)
    acc = xdd[3:6] if d == 6 else ca.DM.zeros(3)
    wrench, com = model.support_wrench(ca, robot, R, pos, acc, om, om_d, feet, m)
    A_pinv = ca.reshape(P.get(p, "A_pinv"), 3 * m, 6)
    Nmat = ca.reshape(P.get(p, "Nmat"), 3 * m, 3 * m - 6)
    f = A_pinv @ wrench + (Nmat @ s["z"] if energy else 0)  # (3m,) world
    tau = model.joint_torques(ca, q, R, f, eta, L)
    qddd = None
    if jerk_on:
        qddd = ca.jtimes(qdd, y, yd) + ca.jtimes(qdd, yd, ydd) + ca.jtimes(qdd, ydd, s["u"])
    _joint_rows(
        ca, rows, P, p, stance.support, (q, qd, qdd, qddd, tau), q_margin, (torque_on, ts_on)
    )
    edges = ca.reshape(P.get(p, "edges"), m, 3)  # (nx, ny, c) padded to m rows
    for e in range(m):
        rows.add(
            edges[e, 0] * com[0] + edges[e, 1] * com[1] + edges[e, 2] - m_min,
            0.0,
            ca.inf,
            "static stability margin",
        )
    if energy:
        for i, leg in enumerate(stance.support):
            fi = f[3 * i : 3 * i + 3]
            rows.add(fi[2], 0.0, ca.inf, f"{leg} foot normal force")
            rows.add(
                (mu * fi[2]) ** 2 - fi[0] ** 2 - fi[1] ** 2, 0.0, ca.inf, f"{leg} friction cone"
            )
    return rows, tau


def _joint_rows(
    ca: Any,
    rows: _Rows,
    P: Layout,
    p: Any,
    support: tuple[str, ...],
    joint: tuple[Any, ...],
    q_margin: Any,
    flags: tuple[bool, bool],
) -> None:
    """Every joint's position, velocity, acceleration, [jerk], [torque] and [torque-speed line,
    |τ| + τ_stall |q̇| / ω0 ≤ τ_stall as two two-sided rows] limits, scaled to ±1."""
    q, qd, qdd, qddd, tau = joint
    torque_on, ts_on = flags
    qmin, qmax = (
        ca.reshape(P.get(p, "qmin"), 3, len(support)),
        ca.reshape(P.get(p, "qmax"), 3, len(support)),
    )
    v, a, j = P.get(p, "v"), P.get(p, "a"), P.get(p, "j")
    tq, stall, w0 = P.get(p, "tq"), P.get(p, "stall"), P.get(p, "w0")
    for i, leg in enumerate(support):
        for jj in range(3):
            k = 3 * i + jj
            name = f"{leg}.{JOINT_NAMES[jj]}"
            mid, half = (qmax[jj, i] + qmin[jj, i]) / 2, (qmax[jj, i] - qmin[jj, i]) / 2
            rows.add((q[k] - mid) / (half - q_margin), -1.0, 1.0, f"{name} position limit")
            rows.add(qd[k] / v[jj], -1.0, 1.0, f"{name} velocity limit")
            rows.add(qdd[k] / a[jj], -1.0, 1.0, f"{name} acceleration limit")
            if qddd is not None:
                rows.add(qddd[k] / j[jj], -1.0, 1.0, f"{name} jerk limit")
            if torque_on:
                rows.add(tau[k] / tq[jj], -1.0, 1.0, f"{name} torque limit")
            if ts_on:
                for s_v in (1.0, -1.0):
                    rows.add(
                        (tau[k] + s_v * stall[jj] * qd[k] / w0[jj]) / stall[jj],
                        -1.0,
                        1.0,
                        f"{name} torque-speed line",
                    )


def build(problem: PlanningProblem, d: int, dy: int, objective: str, N: int) -> Nlp:
    """The NLP of this structure (no solver yet: :func:`planners.backends.optimal.solvers
    .attach`). Variables w: vec Y (order·dy × N+1), vec U (dy × N), [T], [vec Z (nz × N+1)].

    The node rows are one small SX function mapped over the nodes, and so are their first and
    second derivatives (:func:`.derivatives.assemble`): CasADi differentiates one node, not N + 1
    copies, so the build time and memory do not grow with N, and the solver evaluates the same SX
    code per node that a fully expanded graph would."""
    ca = casadi()
    m = problem.stance.n
    energy = objective == "min_energy"
    free_time = objective == "min_time"
    nz = 3 * m - 6 if energy else 0
    P = Layout(m, d, dy)
    order = control_order(objective, finite_limits(problem.limits)[0], dy)
    node, rows = _node_function(ca, problem, d, dy, energy, P)
    n_Y, n_U = order * dy * (N + 1), dy * N
    nw = n_Y + n_U + (1 if free_time else 0) + nz * (N + 1)
    sel, n_eval = node_selection(ca, order, dy, nz, N, n_Y, n_U + (1 if free_time else 0))
    rest = _rest(ca, P, objective, order, dy, N, d, nw, n_Y, n_U)
    MX = ca.MX
    w, p = MX.sym("w", nw), MX.sym("p", P.size)
    V = ca.reshape(ca.mtimes(sel, w), node.size1_in(0), n_eval)  # one column per node
    R = node.map(n_eval)(V, p)[0]  # (n_rows, n_eval)
    tau2 = _tau2_function(ca, node).map(n_eval)(V, p)  # (1, n_eval), without the rows' work
    dyn, f_rest = rest(w, p)
    T = w[n_Y + n_U] if free_time else P.get(p, "T")
    h = T / N
    wq = quadrature(order, N)  # copper loss ∫ Σ τ² dt ≈ h Σ wq τ²
    copper = h * ca.mtimes(tau2, ca.DM(wq))
    f = f_rest + (copper / P.get(p, "E_ref") if energy else 0)
    g = ca.vertcat(dyn, ca.vec(R))
    labels, lbg, ubg = _row_labels(rows, order, dy, N)
    nlp = Nlp(
        {"x": w, "p": p, "f": f, "g": g},
        labels,
        lbg,
        ubg,
        dy,
        nz,
        N,
        free_time,
        ca.Function("energy", [w, p], [copper]),
        P,
        order,
        n_rows=len(rows.exprs),
    )
    c_f = h / P.get(p, "E_ref") * ca.DM(wq).T if energy else None  # (1, n_eval): ∂f/∂τ²_e
    nodes = node_derivatives(ca, node, P.size, energy)
    assembly = (rest, sel, (w, p, V, f, g, c_f), dyn.numel())
    nlp.derivatives = assemble(ca, nodes, *assembly)
    nlp.extra.update(derivatives_sx=nodes, assembly=assembly)
    if objective in ("min_jerk", "min_energy") and order == 3:
        _active_set_functions(ca, nlp, node, w, p, g, f)
    # the SQP in (U, T) serves jerk controls without a jerk limit, so the free pose (jerk rows
    # made its QPs cycle; the straight path without one has acceleration controls)
    nlp.extra["time_sqp"] = (
        free_time
        and order == 3
        and N <= TIME_SQP_MAX_NODES
        and not finite_limits(problem.limits)[0]
    )
    time_functions(ca, nlp, nodes)
    return nlp


def time_functions(ca: Any, nlp: Nlp, nodes: dict[str, Any]) -> None:
    """What :mod:`.timed` evaluates for ``min_time`` on the free pose without a jerk limit
    (else nothing): the node rows and their Jacobians at every node, and the node Hessians of a
    Lagrangian of the rows, mapped and dense, from one node's (``nodes``: SX functions or their
    compiled code)."""
    if not nlp.extra.get("time_sqp"):
        return
    jac, hess = nodes["node_jac"], nodes["node_hess"]
    n_eval = nlp.N + 1
    V, p = ca.MX.sym("V", jac.size1_in(0), n_eval), ca.MX.sym("p", jac.size1_in(1))
    mu = ca.MX.sym("mu", jac.size1_out(0), n_eval)
    R, J = jac.map(n_eval).call([V, p])
    H = hess.map(n_eval).call([V, p, mu, ca.MX.zeros(1, n_eval)])[0]
    nlp.node_jac = ca.Function("node_jac", [V, p], [ca.densify(R), ca.densify(J)])
    nlp.node_hess = ca.Function("node_hess", [V, p, mu], [ca.densify(H)])
    if "time_qp" not in nlp.extra:  # a step's QP where its working set does not settle
        n = nlp.N * nlp.n_y + 1  # (U, T); rows: the goal state, then node rows or T's step
        sp = {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(3 * nlp.n_y + QP_ROWS, n)}
        nlp.extra["time_qp"] = ca.conic("time_qp", "daqp", sp, {"error_on_fail": False})


def _active_set_functions(ca: Any, nlp: Nlp, node: Any, w: Any, p: Any, g: Any, f: Any) -> None:
    """What :mod:`.active` evaluates: every row and the objective from w (``g_fn``), the node
    rows at every node [with τ and its Jacobian by the node's variables, for min_energy]
    (``node_values``) and a node row's gradient (``node_vjp``), all dense."""
    nlp.g_fn = ca.Function("g", [w, p], [ca.densify(g), ca.densify(f)])
    n_v, n_eval = node.size1_in(0), nlp.N + 1
    v, pv = ca.SX.sym("v", n_v), ca.SX.sym("p", p.numel())
    rows, _, tau = node(v, pv)
    cse = {"cse": True}  # common subexpressions shared: fewer operations, a longer build
    mu = ca.SX.sym("mu", rows.numel())  # one row's gradient: cheaper than the node's Jacobian
    vjp = ca.densify(ca.jtimes(rows, v, mu, True))
    nlp.node_vjp = ca.Function("node_vjp", [v, pv, mu], [vjp], cse)
    outs = [rows] + ([tau, ca.densify(ca.jacobian(tau, v))] if nlp.n_z else [])
    one = ca.Function("node_values", [v, pv], outs, cse)
    nlp.node_values = mapped_values(ca, one, n_eval)
    nlp.node_sx = {"node_values": one, "node_vjp": nlp.node_vjp}


def mapped_values(ca: Any, one: Any, n_eval: int) -> Any:
    """``one`` node's values (an SX function, or its compiled code) at every node, dense."""
    V, p = ca.MX.sym("V", one.size1_in(0), n_eval), ca.MX.sym("p", one.size1_in(1))
    each = one.map(n_eval).call([V, p])
    return ca.Function("node_values", [V, p], [ca.densify(o) for o in each])


def _node_function(
    ca: Any, problem: PlanningProblem, d: int, dy: int, energy: bool, P: Layout
) -> tuple[Any, _Rows]:
    """One node's rows, Σ τ² and τ as an SX function of its variables v = (y, ẏ, ÿ, u, z) and p."""
    m = problem.stance.n
    nz = 3 * m - 6 if energy else 0
    SX = ca.SX
    p = SX.sym("p", P.size)
    sizes = {"y": dy, "yd": dy, "ydd": dy, "u": dy, "z": max(nz, 1)}
    v = SX.sym("v", sum(sizes.values()))
    s, k = {}, 0
    for name, n in sizes.items():
        s[name] = v[k : k + n]
        k += n
    rows, tau = _node_rows(ca, problem, d, dy, energy, P, p, s)
    return ca.Function("node", [v, p], [ca.vertcat(*rows.exprs), ca.sumsqr(tau), tau]), rows


def _tau2_function(ca: Any, node: Any) -> Any:
    v, p = ca.SX.sym("v", node.size1_in(0)), ca.SX.sym("p", node.size1_in(1))
    return ca.Function("tau2", [v, p], [node(v, p)[1]])


def _rest(
    ca: Any,
    P: Layout,
    objective: str,
    order: int,
    dy: int,
    N: int,
    d: int,
    nw: int,
    n_Y: int,
    n_U: int,
) -> Any:
    """Everything but the node rows, as one SX function (w, p) → (dynamics rows, objective
    without the copper loss): exact integration between nodes, the jerk cost, [T]."""
    SX = ca.SX
    w, p = SX.sym("w", nw), SX.sym("p", P.size)
    Y = ca.reshape(w[:n_Y], order * dy, N + 1)
    U = ca.reshape(w[n_Y : n_Y + n_U], dy, N)
    T = w[n_Y + n_U] if objective == "min_time" else P.get(p, "T")
    h = T / N
    y, yd, u = Y[:dy, :-1], Y[dy : 2 * dy, :-1], U
    if order == 3:
        ydd = Y[2 * dy :, :-1]
        dyn = [
            Y[:dy, 1:] - (y + h * yd + h**2 / 2 * ydd + h**3 / 6 * u),
            Y[dy : 2 * dy, 1:] - (yd + h * ydd + h**2 / 2 * u),
            Y[2 * dy :, 1:] - (ydd + h * u),
        ]
    else:  # u is the acceleration
        dyn = [Y[:dy, 1:] - (y + h * yd + h**2 / 2 * u), Y[dy : 2 * dy, 1:] - (yd + h * u)]
    # one interval's rows together, as the stage-wise solvers want them
    dyn_rows = ca.vec(ca.vertcat(*dyn))
    B = ca.reshape(P.get(p, "B"), d, dy)
    wts = P.get(p, "weights")  # (d,) jerk weights
    if order == 3:
        jerk_cost = h * ca.sumsqr(ca.diag(wts) @ (B @ U))
    else:
        jerk_cost = ca.sumsqr(ca.diag(wts) @ (B @ ca.diff(U, 1, 1))) / h
    T_ref, J_ref = P.get(p, "T_ref"), P.get(p, "J_ref")
    if objective == "min_jerk":
        J = jerk_cost / J_ref
    elif objective == "min_energy":
        J = REG_ENERGY * jerk_cost / J_ref
    else:
        J = T / T_ref + REG_TIME * jerk_cost / J_ref
    return ca.Function("rest", [w, p], [dyn_rows, J])


def _row_labels(
    rows: _Rows, order: int, dy: int, N: int
) -> tuple[list[str], np.ndarray, np.ndarray]:
    n_eval = N + 1 if order == 3 else 2 * N
    n_dyn = order * dy * N
    if order == 3:
        labels = [f"{lab} at node {k}" for k in range(N + 1) for lab in rows.labels]
    else:
        labels = [f"{lab} at the start of interval {k}" for k in range(N) for lab in rows.labels]
        labels += [f"{lab} at the end of interval {k}" for k in range(N) for lab in rows.labels]
    lbg = np.concatenate([np.zeros(n_dyn), np.tile(rows.lo, n_eval)])
    ubg = np.concatenate([np.zeros(n_dyn), np.tile(rows.hi, n_eval)])
    if not len(labels) == len(rows.exprs) * n_eval:
        raise RuntimeError("optimal: the row labels do not match the rows")
    return ["dynamics"] * n_dyn + labels, lbg, ubg
