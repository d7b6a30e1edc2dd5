"""Back-end ``optimal``: direct optimal control of the posture transition (CasADi + Ipopt).

**Variables.** The body pose x = (ψ, θ, φ[, x, y, z]) (translation when the goal or the start
moves the body) is x = x0 + B y: B = I (the pose is free between start and goal) or, with
``options.follow_path``, B = x1 − x0 (one coordinate σ: the straight Euler-linear path, only
the time law is optimised). y is a triple integrator on N + 1 nodes (``options.nodes``,
default 40) with piecewise-constant jerk as the control, integrated exactly; T is a parameter
(``min_jerk``, ``min_energy``) or a variable (``min_time``). ``min_time`` on the straight path
(``follow_path``) without a jerk limit uses a double integrator instead (piecewise-constant
acceleration: a time-optimal profile is bang-bang in acceleration), with every constraint
imposed at both ends of each interval and the acceleration steps at the nodes declared as the
trajectory's ``breaks``.

**Joints.** The closed-form IK of the project (knee-down branch) is written symbolically, and
q̇, q̈ (and q⃛ where a jerk limit is given) follow by automatic differentiation along the
state, so every joint constraint is exact at the nodes: position, velocity, acceleration and
jerk limits, the torque limit and the torque-speed line |τ| + τ_stall |q̇| / ω0 ≤ τ_stall (as
four smooth rows), the static stability margin (linear in the CoM: the support polygon is
fixed), reachability (|l2 − l3| ≤ D ≤ l2 + l3) and the singularity floor. Torques are the
verifier's: the body's Newton–Euler wrench through the minimum-norm foot forces, or, for
``min_energy``, through forces f = A⁺ w + N z where z (the internal forces, null space of the
equilibrium map) are variables at the nodes — so every force balances the wrench exactly — with
f_z ≥ 0 and |f_t| ≤ μ f_z. Body clearance is left to the verifier.

**Objectives** (jerk of translation weighted by 1/ℓ², ℓ the feet's mean distance from their
centroid: a body rotation of 1 rad moves a foot by about ℓ):

- ``min_jerk``: ∫ ‖jerk‖² dt at the given T or, without one, the quintic's minimal T — from rest
  to rest with no active limit it reproduces the quintic (to O(1/N²));
- ``min_energy``: ∫ Σ τ² dt over the support joints (copper loss) plus 1e-3 of the normalised
  jerk cost (to keep the motion smooth), at the same T;
- ``min_time``: T plus 1e-4 of the normalised jerk cost (with acceleration controls, of the
  jerk of the steps, Σ ‖Δu‖² / h).

**Solver.** The NLP is built once per structure (N, pose dimension, follow_path, objective,
support set, robot, which limits are finite) and cached per process; start, goal, feet, limits
and T are parameters. ``min_jerk`` first tries an exact active-set path (:func:`_active_set`:
the relaxation without node rows, then a primal active-set SQP on the rows that bind), whose
fixed point is a KKT point of the same NLP; Ipopt takes over where it does not converge.
Ipopt (MUMPS) runs quiet with ``max_cpu_time`` from the remaining
budget, warm-started from the quintic; one solve at a time per process (a lock: MUMPS is not
thread-safe). Ipopt's status becomes a status: converged → the verifier decides; infeasible →
``infeasible`` naming the constraint with the largest multiplier; CPU time → ``budget_exceeded``;
other → ``solver_failed``, with Ipopt's status in ``details``.

**Between nodes** the output is the exact piecewise-cubic pose, sampled wherever asked; the
verifier checks it densely. Where a limit is exceeded between nodes, that limit is tightened by
the overshoot (plus 0.1 %) and the NLP solved again from its last solution, at most 4 rounds
(``details.round_log``); a plan that still breaks a limit is never ok.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from ..limits import Limits
from ..planning import (
    BackendInfo,
    BackendOutput,
    FieldError,
    PlanningProblem,
    Status,
    verification_grid,
)
from ..robot import GRAVITY, JOINT_NAMES
from ..statics import body_wrench, equilibrium_basis, wrench_about_centroid
from ..trajectory import Trajectory, map_euler_motion
from ..verify import FeasibilityReport, verify
from ..workspace import check_pose
from ._common import failure_values, start_euler_rates

OBJECTIVES = ("min_jerk", "min_energy", "min_time")
DEFAULT_NODES = 40
MAX_ROUNDS = 4
TIGHTEN_MARGIN = 1e-3  # relative, added to each measured overshoot
REG_ENERGY = 1e-3  # weight of the normalised jerk cost in min_energy
REG_TIME = 1e-4  # … and in min_time
T_BOUNDS = (1e-3, 60.0)  # s, min_time
BIG = 1e9  # stands for an infinite limit inside the NLP
ACTIVE_SET_ITERATIONS = 20  # min_jerk's active-set SQP, before Ipopt
ACTIVE_SET_TOL = 1e-9  # its relative step at convergence
ACTIVE_SET_BACKOFF = 1e-7  # its active rows' distance inside their bound (rows are scaled to ±1)
SCALES = ("velocity", "acceleration", "jerk", "torque", "torque_speed")
_EXTRA_OPTS: dict[str, Any] = {}  # extra Ipopt options for experiments (bench), none by default
_LOCK = threading.Lock()  # one Ipopt solve per process at a time
_CACHE: dict[tuple[Any, ...], _Nlp] = {}
_CHECK_SCALE = {
    "joint_velocity": "velocity",
    "joint_acceleration": "acceleration",
    "joint_jerk": "jerk",
    "joint_torque": "torque",
    "torque_speed": "torque_speed",
}


@dataclass
class _Nlp:
    solver: Any
    labels: list[str]  # one per constraint row
    lbg: np.ndarray
    ubg: np.ndarray
    n_y: int  # d' (dimension of y)
    n_z: int  # internal-force coordinates per node (0 unless min_energy)
    N: int
    free_time: bool
    build_s: float
    energy_fn: Any  # (w, p) → ∫ Σ τ² dt
    stop: Any  # the iteration callback that ends a solve at the deadline
    layout: _Layout
    order: int = 3  # 3: jerk controls, state (y, ẏ, ÿ); 2: acceleration controls, (y, ẏ)
    g_fn: Any = None  # (w, p) → (g, J): every row and the objective (active-set path)
    node_jac: Any = None  # (y, ẏ, ÿ, u, p) → (rows, 4 dy): one node's rows by its state
    n_rows: int = 0  # constraint rows per node


def _casadi() -> Any:
    import casadi  # heavy: imported only by this back-end

    return casadi


class OptimalBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="optimal",
        summary="direct optimal control (CasADi/Ipopt): min_jerk, min_energy (foot forces "
        "chosen) or min_time, the pose free between start and goal",
        moving_start=True,
        paths=("euler",),
    )

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        opt = problem.options
        objective = opt.objective
        if objective not in OBJECTIVES:
            msg = f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}"
            raise FieldError(("options", "objective"), msg)
        if opt.duration is not None and objective == "min_time":
            raise FieldError(("options", "duration"), "min_time chooses T; leave duration out "
                             "or use min_jerk or min_energy")  # fmt: skip
        st, g = problem.start, problem.goal
        ends = _check_ends(problem)
        if ends is not None:
            return ends
        translate = bool(np.any(g.position != st.position) or np.any(st.velocity)
                         or np.any(st.acceleration))  # fmt: skip
        d = 6 if translate else 3
        x0 = np.concatenate([st.euler, st.position])[:d]
        x1 = np.concatenate([g.euler, g.position])[:d]
        Ed0, Edd0 = start_euler_rates(problem)
        v0 = np.concatenate([Ed0, st.velocity])[:d]
        a0 = np.concatenate([Edd0, st.acceleration])[:d]
        if not np.any(x1 - x0) and st.at_rest:
            return _hold(problem, x0, d)
        if opt.follow_path and not st.at_rest:
            raise FieldError(("options", "follow_path"), "follow_path starts at rest; a moving "
                             "start needs the free pose (follow_path false)")  # fmt: skip
        B = (x1 - x0)[:, None] if opt.follow_path else np.eye(d)
        ref = _reference(problem, x0, v0, a0, x1, d, deadline)
        if isinstance(ref, BackendOutput):
            return ref
        T_ref = ref
        N = opt.nodes
        t_build = time.perf_counter()
        nlp = _get_nlp(problem, d, B.shape[1], objective)
        build_s = time.perf_counter() - t_build
        lim = problem.limits
        scale = dict.fromkeys(SCALES, 1.0)
        extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
        # warm start: the general quintic to the goal at T_ref, as y
        y_start = np.concatenate([np.zeros(B.shape[1]), np.linalg.lstsq(B, v0, rcond=None)[0],
                                  np.linalg.lstsq(B, a0, rcond=None)[0]])  # fmt: skip
        y_goal = np.ones(1) if opt.follow_path else x1 - x0
        w0 = _warm_start(nlp, y_start, y_goal, T_ref)
        lam = None
        details: dict[str, Any] = {"objective": objective, "nodes": N, "pose_dimension": d,
                                   "follow_path": opt.follow_path, "T_reference": T_ref,
                                   "cache": "hit" if build_s < 1e-3 else "built",
                                   "controls": "jerk" if nlp.order == 3 else "acceleration",
                                   "build_s": build_s}  # fmt: skip
        rounds: list[dict[str, Any]] = []
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0.01:
                return BackendOutput(Status.BUDGET_EXCEEDED, None,
                                     f"budget ran out after {len(rounds)} solves",
                                     {**details, "round_log": rounds})  # fmt: skip
            p = _params(problem, nlp, x0, B, y_start, y_goal, T_ref, scale, extra)
            t0 = time.perf_counter()
            with _LOCK:  # the NLP's CasADi functions: one solve per process at a time
                fast = _active_set(nlp, p, y_start, y_goal, T_ref, deadline)
            if fast is not None:  # a KKT point of the NLP: Ipopt not needed
                w, f_opt, its = fast
                ipopt = "not_run"
                rounds.append({"solver": "active_set", "ipopt": ipopt, "iterations": its,
                               "solve_s": time.perf_counter() - t0, "scale": dict(scale),
                               "extra": dict(extra)})  # fmt: skip
            else:
                lbx, ubx = _var_bounds(nlp, y_start, y_goal)
                args: dict[str, Any] = dict(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg,
                                            ubg=nlp.ubg)  # fmt: skip
                if lam is not None:
                    args.update(lam_x0=lam[0], lam_g0=lam[1])
                with _LOCK:
                    solver = nlp.solver
                    t0 = time.perf_counter()
                    nlp.stop.deadline = deadline  # Ipopt stops at its next iteration past it
                    sol = solver(**args)
                    stats = solver.stats()
                    solve_s = time.perf_counter() - t0
                ipopt = str(stats.get("return_status", "unknown"))
                w, f_opt = np.asarray(sol["x"]).ravel(), float(sol["f"])
                rounds.append({"solver": "ipopt", "ipopt": ipopt,
                               "iterations": int(stats.get("iter_count", -1)),
                               "solve_s": solve_s, "scale": dict(scale),
                               "extra": dict(extra)})  # fmt: skip
                lam_g = np.asarray(sol["lam_g"]).ravel()
                bad = _ipopt_status(ipopt, nlp, lam_g, details, rounds)
                if bad is not None:
                    return bad
                lam = (np.asarray(sol["lam_x"]).ravel(), lam_g)
            motion = _Motion(problem, nlp, w, x0, B, d, T_ref)
            n_breaks = N - 1 if nlp.order == 2 else 0
            dense = motion(verification_grid(motion.T, n_breaks))
            rep = verify(problem.robot, problem.stance, dense, lim)
            over = _tighten(rep, scale, extra)
            rounds[-1].update(T=motion.T, overshoot=over)
            if not over or len(rounds) >= MAX_ROUNDS:
                break
            w0 = w
        energy = float(nlp.energy_fn(w, p))
        details.update(T=motion.T, rounds=len(rounds), round_log=rounds, ipopt_status=ipopt,
                       iterations=sum(r["iterations"] for r in rounds),
                       objective_value=f_opt, copper_loss_nodes=energy)  # fmt: skip
        message = ""
        if not rep.feasible:  # plan() reports it infeasible, with the verifier's reasons
            message = f"a limit was still exceeded after {len(rounds)} tightening rounds"
        return BackendOutput(Status.OK, message=message, details=details, motion=motion,
                             duration=motion.T, n_breaks=n_breaks)  # fmt: skip


def _check_ends(problem: PlanningProblem) -> BackendOutput | None:
    """A start or goal pose outside the workspace is ``infeasible`` with what fails there."""
    for name, s in (("start", problem.start), ("goal", problem.goal)):
        pf = check_pose(problem.robot, problem.stance, s.position, s.euler, problem.limits)
        if pf.failures:
            values = failure_values(problem, pf)
            return BackendOutput(Status.INFEASIBLE, None,
                                 f"the {name} pose is outside the workspace: " + "; ".join(values),
                                 {"violation": {"at": name, "failures": list(pf.failures),
                                                "values": values}})  # fmt: skip
    return None


def _hold(problem: PlanningProblem, x0: np.ndarray, d: int) -> BackendOutput:
    opt = problem.options
    T = opt.duration if opt.duration is not None else max(opt.dt, opt.min_duration, 1e-3)

    def motion(t: np.ndarray) -> Trajectory:
        n = len(t)
        z = np.zeros((n, 3))
        E = np.tile(problem.start.euler, (n, 1))
        p = np.tile(problem.start.position, (n, 1))
        return map_euler_motion(problem.robot, problem.stance, t, p, z, z, E, z, z).trajectory

    return BackendOutput(Status.OK, details={"T": T, "null_move": True, "objective":
                         opt.objective}, motion=motion, duration=T)  # fmt: skip


def _reference(
    problem: PlanningProblem, x0: np.ndarray, v0: np.ndarray, a0: np.ndarray, x1: np.ndarray,
    d: int, deadline: float,
) -> float | BackendOutput:  # fmt: skip
    """T for min_jerk / min_energy (the request's, else the quintic's minimum) and the warm
    start's T for min_time."""
    from .quintic import QuinticBackend

    opt = problem.options
    if opt.duration is not None and opt.objective != "min_time":
        return float(opt.duration)
    q = QuinticBackend().solve(replace(problem, options=replace(opt, duration=None)), deadline)
    if q.duration is not None and q.status == Status.OK:
        return max(float(q.duration), opt.min_duration)
    if opt.objective == "min_time":
        return 1.0  # a start for the search; the quintic found none along the straight path
    raise FieldError(("options", "duration"), f"{opt.objective} needs a duration: the quintic "
                     f"found no reference T ({q.message}); give options.duration")  # fmt: skip


def _ipopt_status(
    ipopt: str, nlp: _Nlp, lam_g: np.ndarray, details: dict[str, Any],
    rounds: list[dict[str, Any]],
) -> BackendOutput | None:  # fmt: skip
    info = {**details, "ipopt_status": ipopt, "round_log": rounds}
    if ipopt in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        return None
    if ipopt in ("Infeasible_Problem_Detected", "Restoration_Failed"):
        k = int(np.argmax(np.abs(lam_g))) if len(lam_g) else -1
        binding = nlp.labels[k] if k >= 0 else "unknown"
        info["binding"] = binding
        return BackendOutput(Status.INFEASIBLE, None,
                             f"Ipopt: {ipopt}; the constraint with the largest multiplier is "
                             f"{binding}", info)  # fmt: skip
    if ipopt in ("Maximum_CpuTime_Exceeded", "User_Requested_Stop"):
        return BackendOutput(Status.BUDGET_EXCEEDED, None,
                             "Ipopt ran out of the budget's CPU time", info)  # fmt: skip
    return BackendOutput(Status.SOLVER_FAILED, None, f"Ipopt: {ipopt}", info)


def _tighten(rep: FeasibilityReport, scale: dict[str, float], extra: dict[str, float]) -> dict:
    """Tighten each limit a check exceeds between nodes by its overshoot; returns what was
    over (empty: nothing to do, or nothing tightening can fix)."""
    over: dict[str, float] = {}
    for c in rep.failed:
        w = c.worst
        if w is None:
            continue
        if c.name in _CHECK_SCALE:
            key = _CHECK_SCALE[c.name]
            scale[key] /= w.ratio * (1.0 + TIGHTEN_MARGIN)
            over[c.name] = w.ratio
        elif c.name == "joint_position":
            extra["q_margin"] += -w.margin * (1.0 + TIGHTEN_MARGIN) + 1e-6
            over[c.name] = w.ratio
        elif c.name == "stability":
            extra["stability"] += -w.margin * (1.0 + TIGHTEN_MARGIN) + 1e-6
            over[c.name] = w.ratio
        elif c.name == "singularity":
            extra["floor"] *= min(w.ratio, 2.0) * (1.0 + TIGHTEN_MARGIN)
            over[c.name] = w.ratio
        elif c.name == "friction_cone" and math.isfinite(w.ratio):
            extra["friction"] /= w.ratio * (1.0 + TIGHTEN_MARGIN)
            over[c.name] = w.ratio
    return over


# ---- the NLP ---------------------------------------------------------------------------------


def _order(objective: str, jerk_limited: bool, dy: int) -> int:
    """The integrator's order: acceleration controls (2, the steps of a bang-bang profile, as in
    time-optimal path parameterisation) for ``min_time`` on the straight path (``dy`` = 1)
    without a jerk limit, else jerk (3). The free pose keeps jerk controls: acceleration
    controls check every interval at both ends, twice the constraint rows of 3–6 coordinates,
    too slow for a request's budget there."""
    return 2 if objective == "min_time" and not jerk_limited and dy == 1 else 3


def _key(problem: PlanningProblem, d: int, dy: int, objective: str) -> tuple[Any, ...]:
    lim = problem.limits
    finite = tuple(bool(np.isfinite(getattr(lim, n)).any())
                   for n in ("jerk", "torque", "omega_no_load"))  # fmt: skip
    return (problem.options.nodes, d, dy, objective, problem.stance.support,
            problem.robot.model_dump_json(), finite)  # fmt: skip


def _get_nlp(problem: PlanningProblem, d: int, dy: int, objective: str) -> _Nlp:
    key = _key(problem, d, dy, objective)
    with _LOCK:
        nlp = _CACHE.get(key)
        if nlp is None:
            nlp = _build(problem, d, dy, objective)
            if len(_CACHE) > 16:
                _CACHE.pop(next(iter(_CACHE)))
            _CACHE[key] = nlp
    return nlp


def _rotation(ca: Any, E: Any) -> Any:
    """O_R_C of Euler (ψ, θ, φ), Z-Y-X, as planners.rotations."""
    cps, sps = ca.cos(E[0]), ca.sin(E[0])
    cth, sth = ca.cos(E[1]), ca.sin(E[1])
    cph, sph = ca.cos(E[2]), ca.sin(E[2])
    return ca.vertcat(
        ca.horzcat(cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * sth * cph),
        ca.horzcat(sps * cth, cps * cph + sps * sth * sph, -cps * sph + sps * sth * cph),
        ca.horzcat(-sth, cth * sph, cth * cph),
    )


def _build(problem: PlanningProblem, d: int, dy: int, objective: str) -> _Nlp:
    ca = _casadi()
    t_build = time.perf_counter()
    robot, stance, lim = problem.robot, problem.stance, problem.limits
    N, m = problem.options.nodes, stance.n
    idx = stance.leg_index
    l1, l2, l3 = (float(v) for v in robot.link_lengths)
    hips, eta = robot.hip_body[idx], robot.eta[idx]
    jerk_on, torque_on, ts_on = (bool(np.isfinite(getattr(lim, n)).any())
                                 for n in ("jerk", "torque", "omega_no_load"))  # fmt: skip
    energy = objective == "min_energy"
    nz = 3 * m - 6 if energy else 0
    SX = ca.SX

    # parameters (one vector): see _params for the layout
    P = _Layout(m, d, dy)
    p = SX.sym("p", P.size)
    x0, B = P.get(p, "x0"), ca.reshape(P.get(p, "B"), d, dy)
    feet = ca.reshape(P.get(p, "feet"), 3, m)  # columns: feet, world
    A_pinv = ca.reshape(P.get(p, "A_pinv"), 3 * m, 6)
    Nmat = ca.reshape(P.get(p, "Nmat"), 3 * m, 3 * m - 6)
    edges = ca.reshape(P.get(p, "edges"), m, 3)  # (nx, ny, c) padded to m rows
    qmin, qmax = ca.reshape(P.get(p, "qmin"), 3, m), ca.reshape(P.get(p, "qmax"), 3, m)
    v, a, j = P.get(p, "v"), P.get(p, "a"), P.get(p, "j")
    tq, stall, w0 = P.get(p, "tq"), P.get(p, "stall"), P.get(p, "w0")
    floor, m_min, mu, q_margin = (P.get(p, n) for n in ("floor", "m_min", "mu", "q_margin"))
    T_par, T_ref, J_ref, E_ref = (P.get(p, n) for n in ("T", "T_ref", "J_ref", "E_ref"))
    wts = P.get(p, "weights")  # (d,) jerk weights

    # one node: y, ẏ, ÿ, jerk u, internal forces z → constraint rows and Σ τ²
    ys, yds, ydds, us = SX.sym("y", dy), SX.sym("yd", dy), SX.sym("ydd", dy), SX.sym("u", dy)
    zs = SX.sym("z", max(nz, 1))  # unused unless min_energy (then 3m − 6)
    x, xdd = x0 + B @ ys, B @ ydds
    E = x[:3]
    pos = x[3:6] if d == 6 else ca.DM(problem.start.position)
    R = _rotation(ca, E)
    rows: list[Any] = []
    lo: list[float] = []
    hi: list[float] = []
    labels: list[str] = []

    def add(expr: Any, lb: float, ub: float, label: str) -> None:
        rows.append(expr)
        lo.append(lb)
        hi.append(ub)
        labels.append(label)

    q_all = []
    for i in range(m):
        leg = stance.support[i]
        foot = R.T @ (feet[:, i] - pos) - ca.DM(hips[i])
        fx, fy, fz = foot[0], foot[1], foot[2]
        r = ca.sqrt(fx * fx + fy * fy)
        xp = r - l1
        D2 = xp * xp + fz * fz
        A_ = (l2 * l2 + l3 * l3 - D2) / (2 * l2 * l3)
        B_ = (l2 * l2 - l3 * l3 + D2) / (2 * l2 * ca.sqrt(D2))
        q = ca.vertcat(ca.atan2(fy, eta[i] * fx), ca.atan2(fz, xp) + ca.acos(B_),
                       ca.acos(A_) - math.pi)  # fmt: skip
        q_all.append(q)
        add(D2, (l2 - l3) ** 2 * (1 + 1e-6), (l2 + l3) ** 2 * (1 - 1e-6), f"{leg} reach")
        add(r * r * (1 - A_ * A_) - (floor * (l1 + l2 + l3)) ** 2, 0.0, ca.inf,
            f"{leg} singularity floor")  # fmt: skip
    q = ca.vertcat(*q_all)  # (3m,)
    qd = ca.jtimes(q, ys, yds)
    qdd = ca.jtimes(qd, ys, yds) + ca.jtimes(qd, yds, ydds)
    # body rates from R by AD: [ω]× = Ṙ Rᵀ
    Rd = ca.reshape(ca.jtimes(ca.vec(R), ys, yds), 3, 3)
    W = Rd @ R.T
    om = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
    om_d = ca.jtimes(om, ys, yds) + ca.jtimes(om, yds, ydds)
    acc = xdd[3:6] if d == 6 else ca.DM.zeros(3)
    rc = R @ ca.DM(robot.com)
    c_dd = acc + ca.cross(om_d, rc) + ca.cross(om, ca.cross(om, rc))
    F = robot.mass * (c_dd + ca.DM([0.0, 0.0, GRAVITY]))
    I_w = R @ ca.DM(np.asarray(robot.inertia_body)) @ R.T
    M = I_w @ om_d + ca.cross(om, I_w @ om)
    com = pos + rc
    centroid = ca.sum2(feet) / m
    wrench = ca.vertcat(F, M + ca.cross(com - centroid, F))
    f = A_pinv @ wrench + (Nmat @ zs if energy else 0)  # (3m,) world
    tau_list = []
    qs = SX.sym("qs", 3)
    for i in range(m):
        qi = qs
        c1, s1 = ca.cos(qi[0]), ca.sin(qi[0])
        rr = l1 + l2 * ca.cos(qi[1]) + l3 * ca.cos(qi[1] + qi[2])
        fk = ca.vertcat(eta[i] * c1 * rr, s1 * rr, l2 * ca.sin(qi[1]) + l3 * ca.sin(qi[1] + qi[2]))
        Jf = ca.Function("J", [qs], [ca.jacobian(fk, qs)])
        Ji = Jf(q[3 * i : 3 * i + 3])
        tau_list.append(-(Ji.T @ (R.T @ f[3 * i : 3 * i + 3])))
    tau = ca.vertcat(*tau_list)
    if jerk_on:
        qddd = ca.jtimes(qdd, ys, yds) + ca.jtimes(qdd, yds, ydds) + ca.jtimes(qdd, ydds, us)
    for i in range(m):
        leg = stance.support[i]
        for jj in range(3):
            k = 3 * i + jj
            name = f"{leg}.{JOINT_NAMES[jj]}"
            mid, half = (qmax[jj, i] + qmin[jj, i]) / 2, (qmax[jj, i] - qmin[jj, i]) / 2
            add((q[k] - mid) / (half - q_margin), -1.0, 1.0, f"{name} position limit")
            add(qd[k] / v[jj], -1.0, 1.0, f"{name} velocity limit")
            add(qdd[k] / a[jj], -1.0, 1.0, f"{name} acceleration limit")
            if jerk_on:
                add(qddd[k] / j[jj], -1.0, 1.0, f"{name} jerk limit")
            if torque_on:
                add(tau[k] / tq[jj], -1.0, 1.0, f"{name} torque limit")
            if ts_on:  # |τ| + τ_stall |q̇| / ω0 ≤ τ_stall as two two-sided rows
                for s_v in (1.0, -1.0):
                    add((tau[k] + s_v * stall[jj] * qd[k] / w0[jj]) / stall[jj], -1.0, 1.0,
                        f"{name} torque-speed line")  # fmt: skip
    for e in range(m):
        add(edges[e, 0] * com[0] + edges[e, 1] * com[1] + edges[e, 2] - m_min, 0.0, ca.inf,
            "static stability margin")  # fmt: skip
    if energy:
        for i in range(m):
            leg = stance.support[i]
            fi = f[3 * i : 3 * i + 3]
            add(fi[2], 0.0, ca.inf, f"{leg} foot normal force")
            add((mu * fi[2]) ** 2 - fi[0] ** 2 - fi[1] ** 2, 0.0, ca.inf, f"{leg} friction cone")
    node = ca.Function("node", [ys, yds, ydds, us, zs, p], [ca.vertcat(*rows), ca.sumsqr(tau)])
    nodes = node.map(N + 1)

    # decision variables: Y (order·dy × N+1), U (dy × N), [T], [Z (nz × N+1)]
    order = _order(objective, jerk_on, dy)
    Y = SX.sym("Y", order * dy, N + 1)
    U = SX.sym("U", dy, N)
    T = SX.sym("T") if objective == "min_time" else T_par
    Z = SX.sym("Z", max(nz, 1), N + 1)
    h = T / N
    dyn = []
    for k in range(N):
        y, yd, u = Y[:dy, k], Y[dy : 2 * dy, k], U[:, k]
        if order == 3:
            ydd = Y[2 * dy :, k]
            dyn.append(Y[:dy, k + 1] - (y + h * yd + h**2 / 2 * ydd + h**3 / 6 * u))
            dyn.append(Y[dy : 2 * dy, k + 1] - (yd + h * ydd + h**2 / 2 * u))
            dyn.append(Y[2 * dy :, k + 1] - (ydd + h * u))
        else:  # u is the acceleration
            dyn.append(Y[:dy, k + 1] - (y + h * yd + h**2 / 2 * u))
            dyn.append(Y[dy : 2 * dy, k + 1] - (yd + h * u))
    if order == 3:
        U_ext = ca.horzcat(U, U[:, -1])  # the last node's jerk: the last interval's
        g_nodes, tau2 = nodes(Y[:dy, :], Y[dy : 2 * dy, :], Y[2 * dy :, :], U_ext, Z, p)
        jerk_cost = h * ca.sumsqr(ca.diag(wts) @ (B @ U))
        wq = np.ones(N + 1)
        wq[[0, -1]] = 0.5
        copper = h * ca.dot(ca.DM(wq), tau2.T)
        node_labels = [f"{lab} at node {k}" for k in range(N + 1) for lab in labels]
    else:  # every interval's constant acceleration checked at both of its ends
        both = node.map(2 * N)
        zero_u = ca.DM.zeros(dy, 2 * N)
        g_nodes, tau2 = both(ca.horzcat(Y[:dy, :-1], Y[:dy, 1:]),
                             ca.horzcat(Y[dy:, :-1], Y[dy:, 1:]), ca.horzcat(U, U), zero_u,
                             ca.DM.zeros(max(nz, 1), 2 * N), p)  # fmt: skip
        jerk_cost = ca.sumsqr(ca.diag(wts) @ (B @ ca.diff(U, 1, 1))) / h
        copper = h / 2 * ca.sum2(tau2)
        node_labels = [f"{lab} at the start of interval {k}" for k in range(N) for lab in labels]
        node_labels += [f"{lab} at the end of interval {k}" for k in range(N) for lab in labels]
    if objective == "min_jerk":
        J = jerk_cost / J_ref
    elif objective == "min_energy":
        J = copper / E_ref + REG_ENERGY * jerk_cost / J_ref
    else:
        J = T / T_ref + REG_TIME * jerk_cost / J_ref
    g = ca.vertcat(*dyn, ca.vec(g_nodes))
    n_eval = N + 1 if order == 3 else 2 * N
    n_dyn = order * dy * N
    lbg = np.concatenate([np.zeros(n_dyn), np.tile(lo, n_eval)])
    ubg = np.concatenate([np.zeros(n_dyn), np.tile(hi, n_eval)])
    assert len(node_labels) == len(rows) * n_eval == g.numel() - n_dyn
    parts = [ca.vec(Y), ca.vec(U)] + ([T] if objective == "min_time" else [])
    parts += [ca.vec(Z)] if energy else []
    w = ca.vertcat(*parts)
    stop = _deadline_callback(ca, w.numel(), g.numel(), p.numel())
    opts = {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "expand": True,
        "ipopt.max_iter": 300, "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6,
        "ipopt.max_cpu_time": 600.0, "error_on_fail": False, "iteration_callback": stop,
        **({"ipopt.hessian_approximation": "limited-memory"} if objective == "min_jerk" else {}),
        **_EXTRA_OPTS,
    }  # fmt: skip
    solver = ca.nlpsol("optimal", "ipopt", {"x": w, "p": p, "f": J, "g": g}, opts)
    energy_fn = ca.Function("energy", [w, p], [copper])
    g_fn = node_jac = None
    if objective == "min_jerk" and order == 3:
        g_fn = ca.Function("g", [w, p], [g, J])
        node_jac = ca.Function(
            "node_jac",
            [ys, yds, ydds, us, p],
            [ca.jacobian(ca.vertcat(*rows), ca.vertcat(ys, yds, ydds, us))],
        )
    return _Nlp(solver, ["dynamics"] * n_dyn + node_labels, lbg, ubg, dy, nz, N,
                objective == "min_time", time.perf_counter() - t_build, energy_fn, stop,
                P, order, g_fn, node_jac, len(rows))  # fmt: skip


def _deadline_callback(ca: Any, nx: int, ng: int, npar: int) -> Any:
    """An Ipopt iteration callback that asks it to stop once ``deadline`` has passed (the
    request's budget: ``max_cpu_time`` is fixed when the solver is built)."""

    class Deadline(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.deadline = math.inf
            self.construct("deadline", {})

        def get_n_in(self) -> int:
            return int(ca.nlpsol_n_out())

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return str(ca.nlpsol_out(i))

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int) -> Any:
            n = ca.nlpsol_out(i)
            if n == "f":
                return ca.Sparsity.scalar()
            if n in ("x", "lam_x"):
                return ca.Sparsity.dense(nx)
            if n in ("g", "lam_g"):
                return ca.Sparsity.dense(ng)
            if n == "lam_p":
                return ca.Sparsity.dense(npar)
            return ca.Sparsity(0, 0)

        def eval(self, arg: Any) -> list[int]:
            return [1 if time.perf_counter() > self.deadline else 0]

    return Deadline()


class _Layout:
    """Offsets of the parameter vector."""

    def __init__(self, m: int, d: int, dy: int) -> None:
        sizes = {
            "x0": d, "B": d * dy, "feet": 3 * m, "A_pinv": 18 * m, "Nmat": 3 * m * (3 * m - 6),
            "edges": 3 * m, "qmin": 3 * m, "qmax": 3 * m, "v": 3, "a": 3, "j": 3, "tq": 3,
            "stall": 3, "w0": 3, "floor": 1, "m_min": 1, "mu": 1, "q_margin": 1, "T": 1,
            "T_ref": 1, "J_ref": 1, "E_ref": 1, "weights": d,
        }  # fmt: skip
        self.slices: dict[str, slice] = {}
        k = 0
        for name, n in sizes.items():
            self.slices[name] = slice(k, k + n)
            k += n
        self.size = k

    def get(self, p: Any, name: str) -> Any:
        s = self.slices[name]
        return p[s.start : s.stop]


def _finite(a: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(a), a, BIG)


def _params(
    problem: PlanningProblem, nlp: _Nlp, x0: np.ndarray, B: np.ndarray, y_start: np.ndarray,
    y_goal: np.ndarray, T_ref: float, scale: dict[str, float], extra: dict[str, float],
) -> np.ndarray:  # fmt: skip
    """The parameter vector for this request (layout of :class:`_Layout`; CasADi reshapes
    column-major)."""
    lim: Limits = problem.limits
    stance, robot = problem.stance, problem.robot
    idx = stance.leg_index
    feet = stance.feet_world
    _, A_pinv, Nmat = equilibrium_basis(feet)
    hull = stance.hull()
    from ..stance import edge_lines

    e = np.array(edge_lines(hull))
    e = np.vstack([e, np.repeat(e[-1:], stance.n - len(e), axis=0)])[: stance.n]
    d = len(x0)
    ell = float(np.mean(np.linalg.norm(feet - feet.mean(axis=0), axis=1)))
    weights = np.array([1.0, 1.0, 1.0, 1.0 / ell, 1.0 / ell, 1.0 / ell])[:d]
    dx = B @ y_goal  # x1 − x0
    J_ref = max(720.0 * float(np.sum((weights * dx) ** 2)) / T_ref**5, 1e-9)
    from ..metrics import trajectory_torques

    z = np.zeros((1, 3))
    rest = map_euler_motion(robot, stance, np.zeros(1), problem.start.position[None], z, z,
                            problem.start.euler[None], z, z).trajectory  # fmt: skip
    tau0 = trajectory_torques(robot, stance, rest)
    E_ref = max(T_ref * float(np.nansum(tau0**2)), 1e-9)
    vals = {
        "x0": x0, "B": B.flatten(order="F"), "feet": feet.ravel(),
        "A_pinv": A_pinv.flatten(order="F"), "Nmat": Nmat.flatten(order="F"),
        "edges": e.flatten(order="F"), "qmin": lim.q_min[idx].ravel(),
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
        "q_margin": extra["q_margin"], "T": T_ref, "T_ref": T_ref, "J_ref": J_ref,
        "E_ref": E_ref, "weights": weights,
    }  # fmt: skip
    p = np.empty(nlp.layout.size)
    for name, sl in nlp.layout.slices.items():
        p[sl] = np.asarray(vals[name], dtype=float).ravel()
    return p


def _var_bounds(nlp: _Nlp, y_start: np.ndarray, y_goal: np.ndarray) -> tuple[np.ndarray, ...]:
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


def _warm_start(nlp: _Nlp, y_start: np.ndarray, y_goal: np.ndarray, T: float) -> np.ndarray:
    """The general quintic from the start state to the goal at rest in T, at the nodes."""
    from .quintic import general_quintic

    dy, N = nlp.n_y, nlp.N
    t = np.linspace(0.0, T, N + 1)
    y, yd, ydd = general_quintic(y_start[:dy], y_start[dy : 2 * dy], y_start[2 * dy :], y_goal,
                                 T, t)  # fmt: skip
    if nlp.order == 3:
        Y = np.concatenate([y, yd, ydd], axis=1)  # (N+1, 3dy): vec of the (3dy, N+1) matrix
        U = np.diff(ydd, axis=0) / (T / N)
    else:
        Y = np.concatenate([y, yd], axis=1)
        U = np.diff(yd, axis=0) / (T / N)  # each interval's mean acceleration
    return _pack(nlp, Y, U, T)


def _pack(nlp: _Nlp, Y: np.ndarray, U: np.ndarray, T: float) -> np.ndarray:
    """The NLP's variables w from the node states ``Y (N+1, order·dy)`` (rows: y, ẏ[, ÿ]) and
    the controls ``U (N, dy)``: vec Y, vec U, [T], [internal forces, zero]."""
    parts = [Y.ravel(), U.ravel()] + ([np.array([T])] if nlp.free_time else [])
    parts += [np.zeros(nlp.n_z * (nlp.N + 1))]
    return np.concatenate(parts)


def _active_set(
    nlp: _Nlp,
    p: np.ndarray,
    y_start: np.ndarray,
    y_goal: np.ndarray,
    T: float,
    deadline: float,
) -> tuple[np.ndarray, float, int] | None:
    """``min_jerk`` by a primal active-set SQP on its few binding rows, before Ipopt.

    With the states eliminated, the NLP is min Σ_k u_kᵀ H u_k (H = Bᵀ diag(wts)² B) over the
    jerks U (N, dy), with the goal state linear in U and the node rows nonlinear. Its relaxation
    (no node rows) is one linear solve; a relaxation's optimum that satisfies every row is the
    NLP's optimum (the cost is convex and the dynamics linear, so the global one). Otherwise the
    violated rows join the active set, held ``ACTIVE_SET_BACKOFF`` inside their bound by their
    linearisation (each row's gradient from its node's Jacobian), rows whose multiplier has the
    wrong sign leave, and the equality-constrained QP is solved again: a fixed point (feasible,
    multipliers of the right sign, step ≈ 0) satisfies the KKT conditions of the NLP with its
    active bounds moved in by the back-off (as an interior point's answer lies inside them);
    ignoring the rows' curvature only slows convergence. Returns ``(w, objective,
    iterations)``, or None for Ipopt to decide: not ``min_jerk`` with jerk controls, no
    convergence in ``ACTIVE_SET_ITERATIONS`` or by the deadline, or a degenerate active set.
    """
    if nlp.g_fn is None:
        return None
    dy, N = nlp.n_y, nlp.N
    h = T / N
    n_dyn = 3 * dy * N
    s0 = y_start.reshape(3, dy)  # rows y, ẏ, ÿ
    k = np.arange(N + 1)[:, None]  # node
    j = np.arange(N)[None, :]  # interval
    tau = (k - 1 - j) * h  # time from the end of interval j to node k
    # (3, N+1, N): the node states per unit jerk in each interval
    S = np.stack([h**3 / 6 + tau * h**2 / 2 + tau**2 * h / 2, h**2 / 2 + tau * h,
                  np.full_like(tau, h)]) * (k > j)  # fmt: skip
    tk = k * h  # (N+1, 1)
    drift = np.stack([s0[0] + tk * s0[1] + tk**2 / 2 * s0[2], s0[1] + tk * s0[2],
                      np.broadcast_to(s0[2], (N + 1, dy))])  # (3, N+1, dy)  # fmt: skip
    goal = np.stack([y_goal, np.zeros(dy), np.zeros(dy)]) - drift[:, -1, :]  # (3, dy)
    lay = nlp.layout
    B = p[lay.slices["B"]].reshape(dy, -1).T  # (d, dy); stored column-major
    H = np.kron(np.eye(N), B.T @ np.diag(p[lay.slices["weights"]] ** 2) @ B)  # (N dy, N dy)
    eye = np.eye(dy)
    A_goal = np.einsum("lj,cd->lcjd", S[:, -1, :], eye).reshape(3 * dy, N * dy)
    lo, hi = nlp.lbg[n_dyn:], nlp.ubg[n_dyn:]
    g = np.zeros(len(lo))
    u = np.zeros((N, dy))
    states = drift.copy()  # (3, N+1, dy) at u
    # node row (index into g after the dynamics) → (its target, at its upper bound): a row is
    # held ACTIVE_SET_BACKOFF inside its bound, as an interior point stays (the verifier's rule
    # |value| ≤ limit has no tolerance)
    active: dict[int, tuple[float, bool]] = {}
    for it in range(1, ACTIVE_SET_ITERATIONS + 1):
        if time.perf_counter() > deadline:
            return None
        # the QP: the rows in ``active`` linearised at u and held at their targets
        rows = np.array(list(active), dtype=int)  # in the order they joined
        A_rows = np.zeros((len(rows), N * dy))
        g_rows = np.zeros(len(rows))
        for node in np.unique(rows // nlp.n_rows).tolist():
            kk = min(node, N - 1)  # the last node's jerk is the last interval's
            Jn = np.asarray(nlp.node_jac(states[0, node], states[1, node], states[2, node],
                                         u[kk], p))  # (n_rows, 4 dy)  # fmt: skip
            sel = rows // nlp.n_rows == node
            Jr = Jn[rows[sel] % nlp.n_rows].reshape(-1, 4, dy)  # (r, [y ẏ ÿ u], dy)
            grad = np.einsum("rlc,lj->rjc", Jr[:, :3], S[:, node, :])
            grad[:, kk, :] += Jr[:, 3]
            A_rows[sel] = grad.reshape(-1, N * dy)
            g_rows[sel] = g[rows[sel]]
        # a row dependent on the goal and the rows before it is not held: at the start node
        # only u_0 moves the rows, at the last the goal fixes the state
        keep = _independent(A_goal, A_rows)
        for i in rows[~keep].tolist():
            del active[i]
        rows, A_rows, g_rows = rows[keep], A_rows[keep], g_rows[keep]
        A = np.vstack([A_goal, A_rows])
        b = np.concatenate([(goal - np.einsum("lj,jc->lc", S[:, -1, :], u)).ravel(),
                            np.array([active[i][0] for i in rows]) - g_rows])  # fmt: skip
        m = len(b)
        K = np.block([[H, A.T], [A, np.zeros((m, m))]])
        try:
            sol = np.linalg.solve(K, np.concatenate([-H @ u.ravel(), b]))
        except np.linalg.LinAlgError:
            return None  # dependent active rows: Ipopt handles degeneracy
        if not np.all(np.isfinite(sol)):
            return None
        du = sol[: N * dy].reshape(N, dy)
        lam = sol[N * dy + 3 * dy :]  # ≥ 0 at an upper bound, ≤ 0 at a lower one
        u = u + du
        step = float(np.max(np.abs(du))) / max(float(np.max(np.abs(u))), 1e-300)
        states = drift + S @ u
        w = _pack(nlp, states.transpose(1, 0, 2).reshape(N + 1, 3 * dy), u, T)
        g_all, f = nlp.g_fn(w, p)
        g = np.asarray(g_all).ravel()[n_dyn:]
        violated = np.flatnonzero((g < lo) | (g > hi))
        wrong = [int(i) for i, lam_i in zip(rows, lam, strict=True)
                 if (lam_i < 0 if active[int(i)][1] else lam_i > 0)]  # fmt: skip
        if not len(violated) and not wrong and (not len(rows) or step <= ACTIVE_SET_TOL):
            return w, float(f), it
        for i in wrong:
            del active[i]
        # joining: the most violated row of each node, most violated first
        excess = np.maximum(lo - g, g - hi)[violated]
        order = np.argsort(-excess, kind="stable")
        _, first = np.unique(violated[order] // nlp.n_rows, return_index=True)
        for r in violated[order][np.sort(first)].tolist():
            upper = bool(g[r] > hi[r])
            active[r] = (hi[r] - ACTIVE_SET_BACKOFF if upper else lo[r] + ACTIVE_SET_BACKOFF,
                         upper)  # fmt: skip
    return None


def _independent(A_fixed: np.ndarray, A_rows: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Which rows of ``A_rows (r, n)``, taken in order, are linearly independent of
    ``A_fixed (f, n)`` (full row rank) and of the rows kept before them: (r,) bool, by
    Gram–Schmidt (twice, for orthogonality in floating point)."""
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


class _Motion:
    """The planned pose, exact between nodes: y cubic per interval (constant jerk) or, with
    acceleration controls, quadratic (constant acceleration; its steps at the nodes declared as
    ``breaks``); x = x0 + B y, joints from the mapping; with min_energy, foot forces
    A⁺ w(t) + N z(t) (z linear)."""

    def __init__(self, problem: PlanningProblem, nlp: _Nlp, w: np.ndarray, x0: np.ndarray,
                 B: np.ndarray, d: int, T_ref: float) -> None:  # fmt: skip
        dy, N, o = nlp.n_y, nlp.N, nlp.order
        n_Y = o * dy * (N + 1)
        Y = w[:n_Y].reshape(N + 1, o * dy)
        self.u = w[n_Y : n_Y + dy * N].reshape(N, dy)
        self.y, self.yd = Y[:, :dy], Y[:, dy : 2 * dy]
        self.order = o
        if o == 3:
            self.ydd = Y[:, 2 * dy :]
        else:  # at each node the acceleration of the interval it starts; jerk 0 within
            self.ydd = np.vstack([self.u, self.u[-1:]])
            self.u = np.zeros_like(self.u)
        k = n_Y + dy * N
        self.T = float(w[k]) if nlp.free_time else T_ref
        k += 1 if nlp.free_time else 0
        self.z = w[k:].reshape(N + 1, nlp.n_z) if nlp.n_z else None
        self.problem, self.x0, self.B, self.d, self.N = problem, x0, B, d, N
        # the equilibrium map's factors, once per plan (not per sampling call)
        _, self.A_pinv, self.Nmat = equilibrium_basis(problem.stance.feet_world)

    def __call__(self, t: np.ndarray) -> Trajectory:
        N, h = self.N, self.T / self.N
        k = np.clip((t / h).astype(int), 0, N - 1)
        tau = (t - k * h)[:, None]
        y0, v0, a0, u = self.y[k], self.yd[k], self.ydd[k], self.u[k]
        y = y0 + tau * (v0 + tau * (a0 / 2.0 + tau * u / 6.0))
        yd = v0 + tau * (a0 + tau * u / 2.0)
        ydd = a0 + tau * u
        x, xd, xdd = self.x0 + y @ self.B.T, yd @ self.B.T, ydd @ self.B.T
        pr = self.problem
        n = len(t)
        if self.d == 6:
            p, pd, pdd = x[:, 3:], xd[:, 3:], xdd[:, 3:]
        else:
            p = np.tile(pr.start.position, (n, 1))
            pd = pdd = np.zeros((n, 3))
        traj = map_euler_motion(pr.robot, pr.stance, t, p, pd, pdd, x[:, :3], xd[:, :3],
                                xdd[:, :3]).trajectory  # fmt: skip
        if self.order == 2:
            traj = replace(traj, breaks=h * np.arange(1, N))
        if self.z is None:
            return traj
        feet = pr.stance.feet_world
        R = traj.R
        F, M = body_wrench(pr.robot, R, traj.acceleration, traj.omega, traj.omega_dot)
        w = wrench_about_centroid(feet, traj.position + R @ pr.robot.com, F, M)
        frac = (t / h - k)[:, None]
        z = self.z[k] * (1.0 - frac) + self.z[np.minimum(k + 1, N)] * frac
        f = w @ self.A_pinv.T + z @ self.Nmat.T
        return replace(traj, foot_forces=f.reshape(n, pr.stance.n, 3))
