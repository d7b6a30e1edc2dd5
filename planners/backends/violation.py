"""The straight path's first violation, for the back-ends that plan along it: what fails (check,
leg, joint, the path fraction σ* before it, the values past it) and the closest feasible pose of
the requested motion (``closest``, for ``options.on_infeasible: "closest"``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..paths import PosturePath
from ..planning import PlanningProblem
from ..report import Check
from ..robot import JOINT_NAMES, LEG_NAMES
from ..rotations import matrix_to_euler
from ..workspace import PathLimit, PoseFeasibility, check_pose, path_limit


def straight_path(problem: PlanningProblem) -> PosturePath:
    """The request's straight posture path from its start pose to its goal pose."""
    s, g = problem.start, problem.goal
    return PosturePath(s.position, s.euler, g.position, g.euler, problem.options.path)


def describe_failures(res: PathLimit) -> dict[str, Any]:
    """The first violation along a path as ``{constraint, leg, joint, fraction, failures}``."""
    first = res.failures[0] if res.failures else ""
    leg, _, what = first.partition(".")
    constraint: str
    if first == "stability":
        constraint, leg_name, joint = Check.STABILITY, None, None
    elif what in ("reach", "clearance"):
        constraint, leg_name, joint = Check.REACHABILITY, leg, None
    elif what == "singularity":
        constraint, leg_name, joint = Check.SINGULARITY, leg, None
    elif what in JOINT_NAMES:
        constraint, leg_name, joint = Check.JOINT_POSITION, leg, first
    else:
        constraint, leg_name, joint = "unknown", None, None
    return {
        "constraint": str(constraint),
        "leg": leg_name,
        "joint": joint,
        "fraction": res.fraction,
        "failures": list(res.failures),
    }


CLOSEST_BACKOFF = 1e-4  # of the path: the closest feasible goal lies this far inside σ*


def check_straight_path(problem: PlanningProblem) -> dict[str, Any] | None:
    """None if the straight posture path stays in Q_N; else the first violation, with the values
    that fail just past it (``values``: one plain-text line per failure, SI units)."""
    s, g = problem.start, problem.goal
    # sampled like the quintic's dense pass (401 in s); a violation found is then bisected
    res = path_limit(
        problem.robot,
        problem.stance,
        (s.position, s.euler),
        (g.position, g.euler),
        kind=problem.options.path,
        limits=problem.limits,
        samples=401,
    )
    if res.fraction >= 1.0:
        return None
    out = describe_failures(res)
    path = straight_path(problem)
    sigma = min(1.0, res.fraction + 1e-8) if res.start_feasible else 0.0
    p, R = path.poses(np.array([sigma]))
    pf = check_pose(problem.robot, problem.stance, p[0], matrix_to_euler(R[0]), problem.limits)
    out["values"] = failure_values(problem, pf)
    if res.start_feasible and res.fraction > CLOSEST_BACKOFF:
        # the farthest pose of the motion that is feasible (σ* found to 1e-9), backed off 1e-4
        frac = res.fraction - CLOSEST_BACKOFF
        p, R = path.poses(np.array([frac]))
        euler = (
            problem.start.euler + (problem.goal.euler - problem.start.euler) * frac
            if problem.options.path == "euler"
            else matrix_to_euler(R[0])
        )
        out["closest"] = {"fraction": frac, "position": p[0], "euler": euler}
    return out


def failure_values(problem: PlanningProblem, pf: PoseFeasibility) -> list[str]:
    """What fails at one pose, with numbers: angles against limits, margins against minima."""
    lim, support = problem.limits, problem.stance.support
    lines = []
    for name in pf.failures:
        leg, _, what = name.partition(".")
        if name == "stability":
            lines.append(
                f"static stability margin {pf.margin * 1e3:.1f} mm is below the minimum "
                f"{lim.min_stability_margin * 1e3:.1f} mm (distance of the CoM projection inside "
                "the support polygon)"
            )
            continue
        k, i = support.index(leg), LEG_NAMES.index(leg)
        if what == "reach":
            lines.append(f"{leg}: foot out of reach of the leg")
        elif what == "clearance":
            lines.append(f"{leg}: a link would hit the body outline")
        elif what == "singularity":
            lines.append(
                f"{leg}: normalised manipulability {pf.manipulability[k]:.4f} is below the floor "
                f"{lim.manipulability_floor:.4f}"
            )
        elif what in JOINT_NAMES:
            j = JOINT_NAMES.index(what)
            q, lo, hi = float(pf.q[k, j]), float(lim.q_min[i, j]), float(lim.q_max[i, j])
            side, bound = ("upper", hi) if q > hi else ("lower", lo)
            if abs(q - bound) < 1e-6:  # the crossing itself, found by bisection
                lines.append(f"{name} reaches its {side} limit {bound:.4f} rad")
            else:
                lines.append(f"{name} = {q:.4f} rad, beyond its {side} limit {bound:.4f} rad")
    return lines


def violation_message(v: dict[str, Any]) -> str:
    at = "the start" if v["fraction"] == 0.0 else f"σ = {v['fraction']:.4f} of the path"
    values = v.get("values") or v["failures"]
    return f"the posture path leaves the workspace at {at}: " + "; ".join(values)
