"""The ``optimal`` back-end's structures: what an NLP depends on beyond its parameters
(:func:`structure_key`), the cached NLP of a request (:func:`nlp_for`), the posture coordinates
(:class:`Setup`), the build's expected time against a budget, and the default structures a
worker prepares when it starts (:func:`prepare`)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import FieldError
from ...planning import BackendOutput, PlanningProblem, Status
from ...robot import Robot
from ..kit import PostureEnds
from . import codegen, solvers
from .cache import CACHE
from .derivatives import assemble
from .layout import Nlp
from .options import IPOPT_SOLVERS, OptimalOptions
from .transcription import build, casadi, finite_limits, mapped_values, time_functions

BUILD_BASE_S, BUILD_PER_NODE_S = 0.35, 0.0025  # expected_build_s
BUILD_ENERGY = 2.0  # min_energy's factor: its internal forces and their torque Jacobians


def expected_build_s(nodes: int, objective: str = "min_jerk") -> float:
    """A generous bound on one structure's build (transcription, the active set's functions and
    the solver's set-up), seconds: bench_optimal measures 0.1–0.45 s for 40 to 200 nodes on one
    core, min_energy with a translation up to about 1 s (the machine's speed varies twofold)."""
    factor = BUILD_ENERGY if objective == "min_energy" else 1.0
    return factor * (BUILD_BASE_S + BUILD_PER_NODE_S * nodes)


def build_too_late(
    nodes: int, deadline: float, objective: str = "min_jerk"
) -> BackendOutput | None:
    """A structure that cannot be built in what is left of the budget is refused at once."""
    left = deadline - time.perf_counter()
    need = expected_build_s(nodes, objective)
    if left >= need:
        return None
    why = (
        f"building the NLP for nodes = {nodes} takes about {need:.2f} s, more than the "
        f"{max(left, 0.0):.2f} s of budget left; give a larger budget_s or fewer nodes"
    )
    return BackendOutput(
        Status.BUDGET_EXCEEDED,
        None,
        why,
        {"nodes": nodes, "expected_build_s": need, "budget_left_s": max(left, 0.0)},
    )


WARM_GOALS = (  # (euler rad, translation m): the pose without and with translation (d = 3, 6)
    (np.radians([0.0, 0.0, 5.0]), np.zeros(3)),
    (np.radians([0.0, 0.0, 5.0]), np.array([0.0, 0.0, 0.01])),
)
WARM_OBJECTIVES = (
    ("min_jerk", False),
    ("min_energy", False),
    ("min_time", False),
    ("min_time", True),
)
# one per structure a worker builds at its start, in this order: each objective's pose
# without translation first (d = 3, the usual request), then with it (d = 6)
WARM_STRUCTURES = tuple(
    (objective, follow_path, euler, shift)
    for euler, shift in WARM_GOALS
    for objective, follow_path in WARM_OBJECTIVES
)


def prepare(robot: Robot, part: int | None = None) -> int:
    """Build the NLPs of ``robot``'s default request (its standing stance, its own limits, the
    default options) for every objective, the free pose and the straight path, with and without
    translation (:data:`WARM_STRUCTURES`; only its ``part``-th if given): returns how many were
    built (not found in the cache)."""
    built = 0
    for objective, follow_path, euler, shift in (
        WARM_STRUCTURES if part is None else WARM_STRUCTURES[part : part + 1]
    ):
        pr = PlanningProblem.create(
            robot,
            euler,
            goal_position=robot.default_body_position + shift,
            objective=objective,
            follow_path=follow_path,
        )
        own = pr.options.of(OptimalOptions)
        setup = Setup.of(pr, own)
        built += not nlp_for(pr, setup.d, setup.dy, own)[1]
    return built


@dataclass(frozen=True)
class Setup:
    """The posture coordinates at start and goal (the kit's :class:`PostureEnds`) and the map
    x = x0 + B y (B = I, or the straight path with follow_path)."""

    ends: PostureEnds
    B: np.ndarray

    @property
    def x0(self) -> np.ndarray:
        return self.ends.x0

    @property
    def d(self) -> int:
        return self.ends.d

    @property
    def dy(self) -> int:
        return int(self.B.shape[1])

    @classmethod
    def of(cls, problem: PlanningProblem, own: OptimalOptions) -> Setup:
        if own.follow_path and not problem.start.at_rest:
            raise FieldError(
                ("options", "follow_path"),
                "follow_path starts at rest; a moving start needs the free pose "
                "(follow_path false)",
            )
        ends = PostureEnds.of(problem)
        B = (ends.x1 - ends.x0)[:, None] if own.follow_path else np.eye(ends.d)
        return cls(ends, B)

    @property
    def y_start(self) -> np.ndarray:
        """(y, ẏ, ÿ) at the start, ``(3 dy,)``."""
        lsq = np.linalg.lstsq
        return np.concatenate(
            [
                np.zeros(self.dy),
                lsq(self.B, self.ends.v0, rcond=None)[0],
                lsq(self.B, self.ends.a0, rcond=None)[0],
            ]
        )

    @property
    def y_goal(self) -> np.ndarray:
        return np.ones(1) if self.dy == 1 else self.ends.x1 - self.ends.x0  # dy = 1: follow_path


def structure_key(problem: PlanningProblem, d: int, dy: int, own: OptimalOptions) -> tuple:
    """What an NLP depends on beyond its parameters."""
    return (
        own.nodes,
        d,
        dy,
        own.objective,
        own.solver,
        problem.stance.support,
        problem.robot.model_dump_json(),
        finite_limits(problem.limits),
    )


def nlp_for(problem: PlanningProblem, d: int, dy: int, own: OptimalOptions) -> tuple[Nlp, bool]:
    """The NLP (with its solver) of this structure from the cache, built on a miss: (nlp, hit)."""

    def make() -> Nlp:
        t0 = time.perf_counter()
        with codegen.SYMBOLIC:  # not beside the code generator's own work
            nlp = build(problem, d, dy, own.objective, own.nodes)
            nlp = solvers.attach(nlp, own.solver, own.objective)
            # the compiled node code loaded from the disk cache, or its compile begun
            codegen.prepare(nlp, compilable(nlp, own))
        nlp.build_s = time.perf_counter() - t0  # the transcription and the solver's set-up
        return nlp

    return CACHE.get(structure_key(problem, d, dy, own), make)


def compilable(nlp: Nlp, own: OptimalOptions) -> dict[str, tuple[Any, codegen.Swap]]:
    """The SX functions of one node that :mod:`.codegen` compiles for ``nlp``, each with how to
    put its compiled code in: the active set's (``node_values``, ``node_vjp``) and, where Ipopt
    is the first solver (``min_time``), Ipopt's node derivatives (``node_jac``, ``node_hess``;
    the solver is built again over them, once per function compiled). ``min_jerk`` and
    ``min_energy`` reach Ipopt only where the active set gives up: theirs stay on the VM."""
    ca, n_eval = casadi(), nlp.N + 1
    out: dict[str, tuple[Any, codegen.Swap]] = {}
    if nlp.node_sx:

        def values(ext: Any) -> None:
            nlp.node_values = mapped_values(ca, ext, n_eval)

        def vjp(ext: Any) -> None:
            nlp.node_vjp = ext

        out["node_values"] = (nlp.node_sx["node_values"], values)
        out["node_vjp"] = (nlp.node_sx["node_vjp"], vjp)
    if own.objective == "min_time" and own.solver in IPOPT_SOLVERS:
        nodes = nlp.extra["derivatives_sx"]
        done: dict[str, Any] = {}

        def derivative(name: str) -> codegen.Swap:
            def swap(ext: Any) -> None:
                done[name] = ext
                nlp.derivatives = assemble(ca, {**nodes, **done}, *nlp.extra["assembly"])
                solvers.attach(nlp, own.solver, own.objective)
                time_functions(ca, nlp, {**nodes, **done})

            return swap

        out.update({name: (fn, derivative(name)) for name, fn in nodes.items()})
    return out
