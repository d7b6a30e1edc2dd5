"""The ``ruckig`` back-end: the scaling rounds and Ruckig's answers as statuses (the package
docstring has the method)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import Any, ClassVar

import numpy as np

from ...options import BackendOptions
from ...planning import (
    MAX_T,
    BackendInfo,
    BackendOutput,
    PlanningProblem,
    Status,
)
from ...report import Check, FeasibilityReport
from ...robot import JOINT_NAMES
from ...trajectory import Trajectory
from ..kit import (
    MIN_T,
    PostureEnds,
    hold,
    is_null_move,
    jerk_ratio,
    report_ratios,
    rescale,
)
from ..violation import check_straight_path, violation_message
from .limits import binding_joint, posture_limits, region_torques, shortest_duration
from .profile import Motion, Profile
from .results import calculate
from .shares import (
    DEFAULT_JERK_RAMP_S,
    coarse_ratios,
    dense_ratios,
    jerk_limit,
    table_ratios,
)
from .table import PathTable

MAX_ROUNDS = 8
USE_TARGET = 0.98  # stop once the binding joint limit is used to this share
RELAX_AIM = (1.0 + USE_TARGET) / 2  # with room everywhere, scale up to this share: mid-band


class RuckigBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="ruckig",
        summary="jerk-limited, time-optimal (Ruckig) in posture space from any start state; "
        "phase-synchronised straight path from rest",
        moving_start=True,
        paths=("euler",),
    )
    options: ClassVar[type[BackendOptions]] = BackendOptions  # none of its own

    def warm_up(self) -> None:
        import ruckig  # noqa: F401

        from .kernel import warm_up

        warm_up()  # the rounds' compiled pass

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        st, lim = problem.start, problem.limits
        ends = PostureEnds.of(problem)
        jerk_given = bool(np.isfinite(lim.jerk).all())
        jerk = jerk_limit(lim)
        source = (
            "limits"
            if jerk_given
            else (f"default: acceleration limit / {DEFAULT_JERK_RAMP_S} s (none given)")
        )
        details: dict[str, Any] = {
            "dofs": ["yaw", "pitch", "roll", "x", "y", "z"][: ends.d],
            "synchronization": "phase" if st.at_rest else "time",
            "jerk_limit": {"rad_s3": jerk.tolist(), "source": source},
        }
        if is_null_move(problem):
            return hold(problem, details)
        table = None
        if st.at_rest:  # phase-synchronised from rest: the straight path, checked as the quintic's
            violation = check_straight_path(problem)
            if violation is not None:
                info = {**details, "violation": violation}
                return BackendOutput(Status.INFEASIBLE, None, violation_message(violation), info)
            table = PathTable.of(problem, ends)
        # the quasi-static torques on the straight segment: from rest, read off the table
        tau_region = (
            table.region_torques()
            if table is not None
            else region_torques(problem, ends.x0, ends.x1, ends.d)
        )
        refused = _torque_at_rest(problem, tau_region)
        if refused is not None:
            return BackendOutput(
                Status.LIMITS_TOO_TIGHT, None, refused[0], {**details, "torque_at_rest": refused[1]}
            )
        rates = None if table is None else table.path_rates()
        base = posture_limits(problem, ends.x0, ends.v0, ends.x1, ends.d, jerk, tau_region, rates)
        details["posture_limits"] = {k: v.tolist() for k, v in base.items()}
        T_low, kind = shortest_duration(base, ends.x1 - ends.x0)
        if not T_low <= MAX_T:
            joint = binding_joint(problem, ends.x0, ends.v0, ends.x1, ends.d, jerk, kind)
            why = (
                f"the motion takes at least {T_low:.4g} s under the posture {kind} limit that "
                f"the {kind} limit of {joint} allows, past the longest transition planned "
                f"({MAX_T:g} s)"
            )
            return BackendOutput(Status.LIMITS_TOO_TIGHT, None, why, {**details, "T_min": T_low})
        # the rounds on a coarse grid: from rest read off the table, from a moving start a joint
        # pass there; the chosen profile is then checked densely
        coarse = coarse_ratios if table is None else partial(table_ratios, table)
        found = _rounds(problem, ends, base, details, deadline, coarse)
        if isinstance(found, BackendOutput):
            return found
        chosen = found
        dense_rounds = partial(_rounds, problem, ends, base, details, deadline, dense_ratios)
        if _squeezed(problem, found[0]):  # the answer is not the profile: check it here
            dense = dense_ratios(problem, found[0], ends.d)
            if dense is None or max(dense.values()) <= 1.0:
                details["dense_check"] = dense
            else:  # a limit broken: the rounds again, each checked densely
                details["coarse_rounds"] = {"rounds": found[2], "dense_check": dense}
                found = dense_rounds()
            return _answer(problem, ends, found, details, source)

        def refine(
            traj: Trajectory, report: FeasibilityReport, deadline: float
        ) -> BackendOutput | None:
            """The coarse rounds' choice checked by the verifier's report (its jerk against the
            back-end's own limit where none is given); a limit broken: the dense rounds."""
            dense = {**report_ratios(report), **_own_jerk(problem, traj)}
            if not report[Check.REACHABILITY].passed or max(dense.values()) <= 1.0:
                details["dense_check"] = dense
                return None
            details["coarse_rounds"] = {"rounds": chosen[2], "dense_check": dense}
            return _answer(problem, ends, dense_rounds(), details, source)

        return replace(_answer(problem, ends, chosen, details, source), refine=refine)


def _squeezed(problem: PlanningProblem, profile: Profile) -> bool:
    """A fixed duration shorter than the jerk-limited minimum ``profile``."""
    T = problem.options.duration
    return T is not None and profile.duration > T * (1 + 1e-9)


def _own_jerk(problem: PlanningProblem, traj: Trajectory) -> dict[str, float]:
    """The numerical jerk's worst share of the default jerk limit, where the request and robot
    give none (where they do, the verifier's report has it)."""
    lim = problem.limits
    if np.isfinite(lim.jerk).all():
        return {}
    return jerk_ratio(traj.t, traj.qdd, jerk_limit(lim))  # against the default


def _answer(
    problem: PlanningProblem,
    ends: PostureEnds,
    found: tuple[Profile, dict[str, float], list[dict[str, Any]]] | BackendOutput,
    details: dict[str, Any],
    source: str,
) -> BackendOutput:
    """The chosen profile as the answer: the motion, or below a fixed duration the minimum
    squeezed into it (for plan() to say what fails), or why there is none."""
    if isinstance(found, BackendOutput):
        return found
    profile, scale, rounds = found
    opt = problem.options
    details.update(T=profile.duration, rounds=len(rounds), round_log=rounds, scale=scale)
    if _squeezed(problem, profile) and opt.duration is not None:
        details["min_feasible_T"] = profile.duration
        why = (
            f"T = {opt.duration:.4f} s is shorter than the jerk-limited minimum "
            f"{profile.duration:.4f} s"
        )
        if not problem.start.at_rest:  # squeezing would change the start's rates
            return BackendOutput(Status.INFEASIBLE, None, why, details)
        # from rest, the minimum profile squeezed into T, for plan() to verify: what it
        # breaks, and by how much each limit would have to grow (details.limit_scales)
        squeezed = Motion(problem, profile.lasting(opt.duration), ends.d)
        k = profile.duration / opt.duration  # jerks grow by k³, against its own limit too
        used = next(r["ratios"] for r in rounds if r["T"] == profile.duration) or {}
        details["own_limit_scales"] = {
            "floor": {"jerk": used.get("jerk", 0.0) * k**3},
            "margin": 1.0 / USE_TARGET,  # its search stops at this share of a limit
            "basis": "ruckig's minimum profile squeezed into T, under ruckig's own jerk "
            "limit and the share of the binding limit its search stops at",
            **({"bases": {"jerk": source}} if source != "limits" else {}),
        }
        return BackendOutput(
            Status.INFEASIBLE, None, why, details, motion=squeezed, duration=opt.duration
        )
    motion = Motion(problem, profile, ends.d)
    return BackendOutput(Status.OK, details=details, motion=motion, duration=profile.duration)


def _input(ruckig: Any, problem: PlanningProblem, ends: PostureEnds) -> Any:
    """Ruckig's input: the start state, the goal at rest, the synchronisation and minimum T."""
    d, opt = ends.d, problem.options
    inp = ruckig.InputParameter(d)
    inp.current_position, inp.current_velocity = ends.x0.tolist(), ends.v0.tolist()
    inp.current_acceleration = ends.a0.tolist()
    inp.target_position = ends.x1.tolist()
    inp.target_velocity, inp.target_acceleration = [0.0] * d, [0.0] * d
    at_rest = problem.start.at_rest
    inp.synchronization = ruckig.Synchronization.Phase if at_rest else ruckig.Synchronization.Time
    if opt.duration is not None:
        inp.minimum_duration = opt.duration
    else:  # a tiny move still takes the shortest duration planned (as the quintic's)
        inp.minimum_duration = max(opt.min_duration, MIN_T)
    return inp


Measure = Callable[[PlanningProblem, Profile, int], "dict[str, float] | None"]


def _rounds(
    problem: PlanningProblem,
    ends: PostureEnds,
    base: dict[str, np.ndarray],
    details: dict[str, Any],
    deadline: float,
    measure: Measure,
) -> tuple[Profile, dict[str, float], list[dict[str, Any]]] | BackendOutput:
    """The scaling rounds, each profile's share of every joint limit read by ``measure``."""
    import ruckig  # only here: the back-end that needs it

    d = ends.d
    scale = {"velocity": 1.0, "acceleration": 1.0, "jerk": 1.0}
    rounds: list[dict[str, Any]] = []
    otg, inp = ruckig.Ruckig(d), _input(ruckig, problem, ends)
    best: tuple[Profile, dict[str, float]] | None = None
    while len(rounds) < MAX_ROUNDS:
        if time.perf_counter() > deadline:
            if best is not None:
                break
            why = f"budget ran out after {len(rounds)} scaling rounds"
            return BackendOutput(Status.BUDGET_EXCEEDED, None, why, {**details, "rounds": rounds})
        inp.max_velocity = (base["velocity"] * scale["velocity"]).tolist()
        inp.max_acceleration = (base["acceleration"] * scale["acceleration"]).tolist()
        inp.max_jerk = (base["jerk"] * scale["jerk"]).tolist()
        traj = ruckig.Trajectory(d)
        failed = calculate(ruckig, otg, inp, traj, {**details, "rounds": rounds})
        if failed is not None:
            return failed
        profile = Profile.of(traj, d)
        ratios = measure(problem, profile, d)
        rounds.append({"T": profile.duration, "scale": dict(scale), "ratios": ratios})
        if ratios is None:  # a foot out of reach somewhere: no scale helps, the verifier
            best = (profile, dict(scale))  # will name the leg and the instant
            break
        worst = max(ratios.values())
        if worst <= 1.0:
            if best is None or profile.duration < best[0].duration:
                best = (profile, dict(scale))
            if worst >= USE_TARGET:
                break
        # over a limit: scale that limit down by its overshoot; all within: scale each up
        # towards its own limit (bounded rounds keep the best plan within every limit)
        rescale(scale, ratios, relax=worst <= 1.0, aim=RELAX_AIM)
    if best is None:
        why = (
            f"a joint limit was still exceeded after {MAX_ROUNDS} rounds of scaling the "
            "posture limits"
        )
        return BackendOutput(Status.SOLVER_FAILED, None, why, {**details, "rounds": rounds})
    return best[0], best[1], rounds


def _torque_at_rest(problem: PlanningProblem, tau: np.ndarray) -> tuple[str, dict] | None:
    """A quasi-static torque over its limit on the straight segment (``tau (dof,)``, the
    largest |τ| per joint there): no timing helps."""
    lim = problem.limits
    cap = np.minimum(lim.torque, lim.tau_stall)  # (3,) per joint type, broadcast over legs
    over = tau.reshape(-1, 3) >= cap
    if not over.any():
        return None
    c = int(np.argmax((tau.reshape(-1, 3) / cap).ravel()))
    joint = f"{problem.stance.support[c // 3]}.{JOINT_NAMES[c % 3]}"
    msg = (
        f"no timing meets the limits: the quasi-static torque of {joint} on the way reaches "
        f"{tau[c]:.3f} N·m, over its {cap[c % 3]:.3f} N·m limit even at rest"
    )
    return msg, {"joint": joint, "value_nm": float(tau[c]), "limit_nm": float(cap[c % 3])}
