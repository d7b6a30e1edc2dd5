"""The ``optimal`` back-end's orchestration: set-up, the solve-and-tighten rounds, statuses."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from ...errors import FieldError
from ...options import BackendOptions
from ...planning import BackendInfo, BackendOutput, PlanningProblem, Status
from ...report import Check, FeasibilityReport
from ...trajectory import map_euler_motion
from ...workspace import check_pose
from ..kit import (
    SCALE_OF_CHECK,
    TIGHTEN_MARGIN,
    Refinements,
    hold,
    is_null_move,
    refining,
    rest_to_rest_bound,
)
from ..violation import check_straight_path, failure_values
from . import codegen, solvers
from .active import Solution, WarmStart, active_set
from .cache import CACHE
from .layout import Nlp, params, var_bounds, warm_start
from .options import IPOPT_SOLVERS, OptimalOptions, check_solver
from .sampler import Motion
from .structures import (
    WARM_STRUCTURES,
    Setup,
    build_too_late,
    nlp_for,
    prepare,
    structure_key,
)
from .timed import TimeWarm, time_sqp
from .transcription import casadi

MAX_ROUNDS = 4
REFERENCE_FLOOR_S = 0.2  # s: the shortest T chosen without a quintic to take it from
SCALES = ("velocity", "acceleration", "jerk", "torque", "torque_speed")


class OptimalBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="optimal",
        summary="direct optimal control (CasADi/Ipopt): min_jerk, min_energy (foot forces "
        "chosen) or min_time, the pose free between start and goal",
        moving_start=True,
        paths=("euler",),
        heavy=True,
    )
    options: ClassVar[type[BackendOptions]] = OptimalOptions

    def warm_up(self) -> None:
        """CasADi's import: a fresh worker's first request does not pay for it."""
        casadi()

    def warm_up_parts(self) -> int:
        """The default robot's default structures, one part each (:data:`WARM_STRUCTURES`): a
        few seconds in all, so that a fresh worker's first request of each objective finds its
        NLP built, or waits behind one build only."""
        return len(WARM_STRUCTURES)

    def warm_up_part(self, part: int) -> None:
        from ...presets import DEFAULT_ROBOT, get_preset

        prepare(get_preset(DEFAULT_ROBOT), part)

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        own = problem.options.of(OptimalOptions)
        if problem.options.duration is not None and own.objective == "min_time":
            raise FieldError(
                ("options", "duration"),
                "min_time chooses T; leave duration out or use min_jerk or min_energy",
            )
        check_solver(own.solver, own.objective)
        null = is_null_move(problem)
        if null or problem.options.duration is not None:
            ends = _check_ends(problem)
            if ends is not None:
                return ends
        if null:
            return hold(problem, {"objective": own.objective})
        setup = Setup.of(problem, own)
        ref, path_in_workspace = _reference(problem, setup, own.objective, deadline)
        if not path_in_workspace and problem.options.duration is None:
            ends = _check_ends(problem)
            if ends is not None:
                return ends
        if isinstance(ref, BackendOutput):
            return ref
        key = structure_key(problem, setup.d, setup.dy, own)
        if key not in CACHE:
            late = build_too_late(own.nodes, deadline, own.objective)
            if late is not None:
                return late
        nlp, hit = nlp_for(problem, setup.d, setup.dy, own)
        return refining(_rounds(problem, own, setup, nlp, hit, ref, deadline))


def _rounds(
    problem: PlanningProblem,
    own: OptimalOptions,
    setup: Setup,
    nlp: Nlp,
    hit: bool,
    T_ref: float,
    deadline: float,
) -> Refinements:
    """Solve; plan() verifies the answer densely and sends its report back (the kit's
    :func:`refining`): what is over between nodes is tightened and the NLP solved again
    (≤ MAX_ROUNDS)."""
    scale = dict.fromkeys(SCALES, 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    y_start, y_goal = setup.y_start, setup.y_goal
    w0 = warm_start(nlp, y_start, y_goal, T_ref)  # the general quintic to the goal at T_ref
    carry = _Carry()
    details: dict[str, Any] = {
        "objective": own.objective,
        "nodes": own.nodes,
        "pose_dimension": setup.d,
        "follow_path": own.follow_path,
        "solver": own.solver,
        "T_reference": T_ref,
        "cache": "hit" if hit else "built",
        "build_s": 0.0 if hit else nlp.build_s,
        "controls": "jerk" if nlp.order == 3 else "acceleration",
    }
    rounds: list[dict[str, Any]] = []
    while True:
        if deadline - time.perf_counter() <= 0.01:
            return BackendOutput(
                Status.BUDGET_EXCEEDED,
                None,
                f"budget ran out after {len(rounds)} solves",
                {**details, "round_log": rounds},
            )
        p = params(problem, nlp, setup.x0, setup.B, y_goal, T_ref, scale, extra)
        out = _solve_once(nlp, own, p, (y_start, y_goal, T_ref, w0, carry), deadline)
        w, f_opt, status, log, carry = out
        rounds.append({**log, "scale": dict(scale), "extra": dict(extra)})
        lam_g = carry.lam[1] if carry.lam else np.zeros(0)
        bad = solver_status(status, nlp, lam_g, details, rounds)
        if bad is not None:
            return bad
        motion = Motion(problem, nlp, w, setup.x0, setup.B, T_ref)
        rounds[-1]["T"] = motion.T
        details.update(
            T=motion.T,
            rounds=len(rounds),
            round_log=rounds,
            ipopt_status=status,
            iterations=sum(r["iterations"] for r in rounds),
            objective_value=f_opt,
            copper_loss_nodes=float(nlp.energy_fn(w, p)),
        )
        answer = BackendOutput(
            Status.OK, details=details, motion=motion, duration=motion.T, n_breaks=motion.n_breaks
        )
        rep = yield answer
        over = tighten(rep, scale, extra)
        rounds[-1]["overshoot"] = over
        if not over or len(rounds) >= MAX_ROUNDS:
            break
        w0 = w
    if rep.feasible:
        return None  # the output verified stands
    # plan() reports it infeasible with the verifier's reasons; given again, to say how far
    why = f"a limit was still exceeded after {len(rounds)} tightening rounds"
    return replace(answer, message=why)


@dataclass
class _Carry:
    """What one round hands the next: Ipopt's multipliers (its warm start), the active set's
    end (its warm start), and whether the active set gave up (it is not tried again)."""

    lam: tuple[np.ndarray, np.ndarray] | None = None
    warm: WarmStart | TimeWarm | None = None
    active_failed: bool = False
    gave_up_s: float | None = None  # s: how long it ran before giving up, in this round


def _solve_once(
    nlp: Nlp, own: OptimalOptions, p: np.ndarray, state: tuple[Any, ...], deadline: float
) -> tuple[np.ndarray, float, str, dict[str, Any], _Carry]:
    """One solve: with ``auto`` the active set or the SQP in (U, T) (min_time, where built),
    else or where it does not converge the chosen solver. Returns (w, objective, status, round
    log, what the next round starts from)."""
    y_start, y_goal, T_ref, w0, carry = state
    with solvers.LOCK:  # the NLP's CasADi functions: one solve per process at a time
        codegen.adopt(nlp, deadline)  # node code compiled since the build
    fast_name = "active_set" if nlp.node_values is not None else "time_sqp"  # else min_time
    serves = nlp.node_values is not None or nlp.node_jac is not None
    if own.solver == "auto" and serves and not carry.active_failed:
        t0 = time.perf_counter()
        with solvers.LOCK:
            fast: Solution[WarmStart] | Solution[TimeWarm] | None
            if nlp.node_values is not None:
                warm = carry.warm if isinstance(carry.warm, WarmStart) else None
                fast = active_set(nlp, p, y_start, y_goal, T_ref, deadline, warm)
            else:
                timed = carry.warm if isinstance(carry.warm, TimeWarm) else None
                fast = time_sqp(nlp, p, y_start, y_goal, w0, deadline, timed)
        if fast is not None:  # a KKT point of the NLP: Ipopt not needed
            done = {
                "solver": fast_name,
                "ipopt": "not_run",
                "iterations": fast.iterations,
                "solve_s": time.perf_counter() - t0,
                "node_code": dict(nlp.code),
            }
            return fast.w, fast.f, "not_run", done, replace(carry, warm=fast.warm)
        carry = replace(carry, active_failed=True, gave_up_s=time.perf_counter() - t0)
        if time.perf_counter() >= deadline:  # it stopped at the deadline: nothing left for Ipopt
            stop = {"solver": fast_name, "ipopt": "not_run", "iterations": 0}
            return w0, math.nan, "User_Requested_Stop", {**stop, "solve_s": carry.gave_up_s}, carry
    lbx, ubx = var_bounds(nlp, y_start, y_goal)
    args: dict[str, Any] = dict(x0=w0, p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    if carry.lam is not None:
        args.update(lam_x0=carry.lam[0], lam_g0=carry.lam[1])
    w, f_opt, status, its, solve_s, lam_x, lam_g = solvers.run_nlp_solver(nlp, args, deadline)
    name = "ipopt" if own.solver in IPOPT_SOLVERS else own.solver
    log: dict[str, Any] = {"solver": name, "ipopt": status, "iterations": its, "solve_s": solve_s}
    log["node_code"] = dict(nlp.code)
    if carry.gave_up_s is not None:  # this round's active set gave up first
        log["active_set_gave_up_s"] = carry.gave_up_s
    return w, f_opt, status, log, replace(carry, lam=(lam_x, lam_g), gave_up_s=None)


def _check_ends(problem: PlanningProblem) -> BackendOutput | None:
    """A start or goal pose outside the workspace is ``infeasible`` with what fails there; for
    the goal, with the closest feasible pose of the requested motion (``closest``, for
    ``on_infeasible: "closest"``): where its straight path first leaves Q_N, as on the
    straight-path back-ends (the free pose needs no straight path, but beyond that fraction
    the motion's poses are not known to be reachable)."""
    for name, s in (("start", problem.start), ("goal", problem.goal)):
        pf = check_pose(problem.robot, problem.stance, s.position, s.euler, problem.limits)
        if pf.failures:
            values = failure_values(problem, pf)
            violation: dict[str, Any] = {"at": name, "failures": list(pf.failures)}
            violation["values"] = values
            if name == "goal":  # where the straight path leaves Q_N, and what stops it there
                along = check_straight_path(problem) or {}
                violation = {**violation, **along, "at": "goal", "at_goal": violation}
            return BackendOutput(
                Status.INFEASIBLE,
                None,
                f"the {name} pose is outside the workspace: " + "; ".join(values),
                {"violation": violation},
            )
    return None


def _reference(
    problem: PlanningProblem, setup: Setup, objective: str, deadline: float
) -> tuple[float | BackendOutput, bool]:
    """T for min_jerk / min_energy (the request's, else the quintic's minimum) and the warm
    start's T for min_time; and whether the quintic found the straight path, both ends
    included, inside the workspace (then :func:`_check_ends` has nothing to find)."""
    from ..quintic import QuinticBackend

    opt = problem.options
    if opt.duration is not None and objective != "min_time":
        return _fixed_duration(problem, float(opt.duration), deadline), False
    q = QuinticBackend().solve(replace(problem, options=opt.replace(duration=None)), deadline)
    # from rest, the quintic answers ok or limits_too_tight only past its straight-path check
    checked = problem.start.at_rest and q.status in (Status.OK, Status.LIMITS_TOO_TIGHT)
    if q.duration is not None and q.status == Status.OK:
        return max(float(q.duration), opt.min_duration), checked
    if q.status == Status.LIMITS_TOO_TIGHT:  # no duration helps the free pose either at rest
        info = {"reference": "quintic", **q.details}
        return BackendOutput(q.status, None, q.message, info), checked
    if objective == "min_time":
        return 1.0, checked  # a start for the search; the quintic found none along the path
    # no quintic to take T from (its straight path leaves the workspace, or no retargeting
    # quintic): the free pose may still get there; T is twice the rest-to-rest bound
    bound = _lower_bound(problem)
    T_low = bound[0] if bound is not None else 0.0
    return max(2.0 * T_low, REFERENCE_FLOOR_S, opt.min_duration), checked


def _fixed_duration(problem: PlanningProblem, T: float, deadline: float) -> float | BackendOutput:
    """The request's ``T``, or ``infeasible`` at once where it is below the rest-to-rest bound."""
    from ..quintic import QuinticBackend

    bound = _lower_bound(problem)
    if bound is None or T >= bound[0] * (1 - 1e-9):
        return T
    T_low, limit, joint = bound
    why = (
        f"T = {T:.4f} s is shorter than any motion from rest to rest allows: "
        f"the {limit.replace('_', ' ')} limit of {joint} needs at least {T_low:.4f} s"
    )
    info: dict[str, Any] = {"lower_bound": {"T": T_low, "limit": limit, "joint": joint}}
    q = QuinticBackend().solve(problem, deadline)  # the quintic at T, for plan() to verify
    if q.motion is None:
        return BackendOutput(Status.INFEASIBLE, None, why, info)
    info["own_limit_scales"] = {
        "basis": "the quintic reference at T, which the NLP admits: enough for the "
        "optimum, which may need less"
    }
    return BackendOutput(Status.INFEASIBLE, None, why, info, motion=q.motion, duration=q.duration)


def _lower_bound(problem: PlanningProblem) -> tuple[float, str, str] | None:
    """From rest, a bound no motion beats: the joints must move from their start to their goal
    angles (the IK of both poses), each at best by its own limits' bang-bang profile
    (kit.rest_to_rest_bound). None from a moving start, or where a pose is out of reach."""
    if not problem.start.at_rest:
        return None
    z = np.zeros((2, 3))
    st, g = problem.start, problem.goal
    ends = map_euler_motion(
        problem.robot,
        problem.stance,
        np.arange(2.0),
        np.stack([st.position, g.position]),
        z,
        z,
        np.stack([st.euler, g.euler]),
        z,
        z,
    ).trajectory
    dq = ends.q[1] - ends.q[0]
    if not np.all(np.isfinite(dq)):
        return None
    return rest_to_rest_bound(problem, dq)


def solver_status(
    status: str,
    nlp: Nlp,
    lam_g: np.ndarray,
    details: dict[str, Any],
    rounds: list[dict[str, Any]],
) -> BackendOutput | None:
    """A solver's word as a status: converged (or not run) → None, the verifier decides;
    infeasible → ``infeasible`` naming the row with the largest multiplier; out of time →
    ``budget_exceeded``; anything else → ``solver_failed``."""
    info = {**details, "ipopt_status": status, "round_log": rounds}
    if status in (*solvers.CONVERGED, "not_run"):
        return None
    who = SOLVER_WORDS.get(rounds[-1].get("solver", "ipopt"), "Ipopt") if rounds else "Ipopt"
    if status in ("Infeasible_Problem_Detected", "Restoration_Failed"):
        k = int(np.argmax(np.abs(lam_g))) if len(lam_g) else -1
        binding = nlp.labels[k] if k >= 0 else "unknown"
        info["binding"] = binding
        return BackendOutput(
            Status.INFEASIBLE,
            None,
            f"{who}: {status}; the constraint with the largest multiplier is {binding}",
            info,
        )
    if status in ("Maximum_CpuTime_Exceeded", "User_Requested_Stop"):
        return BackendOutput(Status.BUDGET_EXCEEDED, None, f"{who} ran out of the budget", info)
    return BackendOutput(Status.SOLVER_FAILED, None, f"{who}: {status}", info)


SOLVER_WORDS = {
    "active_set": "The active-set SQP",
    "time_sqp": "The SQP in the jerks and T",
    "ipopt": "Ipopt",
    "sqpmethod": "CasADi's sqpmethod",
    "fatrop": "fatrop",
}


def tighten(rep: FeasibilityReport, scale: dict[str, float], extra: dict[str, float]) -> dict:
    """Tighten each limit a check exceeds between nodes by its overshoot, by the kit's one rule
    (ratio × (1 + TIGHTEN_MARGIN)); position and stability margins move in by the overshoot
    (plus 1 µ), the singularity floor rises by its ratio (at most twofold), friction's μ falls
    by its ratio. Returns what was over (empty: nothing to do, or nothing tightening can fix)."""
    over: dict[str, float] = {}
    grow = 1.0 + TIGHTEN_MARGIN
    for c in rep.failed:
        w = c.worst
        if w is None:
            continue
        if c.name in SCALE_OF_CHECK:
            scale[SCALE_OF_CHECK[c.name]] /= w.ratio * grow
        elif c.name == Check.JOINT_POSITION:
            extra["q_margin"] += -w.margin * grow + 1e-6
        elif c.name == Check.STABILITY:
            extra["stability"] += -w.margin * grow + 1e-6
        elif c.name == Check.SINGULARITY:
            extra["floor"] *= min(w.ratio, 2.0) * grow
        elif c.name == Check.FRICTION_CONE and math.isfinite(w.ratio):
            extra["friction"] /= w.ratio * grow
        else:
            continue
        over[c.name] = w.ratio
    return over
