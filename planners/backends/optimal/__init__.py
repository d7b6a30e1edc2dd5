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
and T are parameters. ``min_jerk`` and ``min_energy`` first try the active-set SQP
(:func:`active.active_set`: the states eliminated, a primal active set on the rows that bind,
Newton steps for min_jerk's quadratic and Gauss–Newton steps, Anderson-accelerated, for
min_energy's sum of squared torques), whose fixed point is a KKT point of the same NLP;
``min_time`` on the free pose without a jerk limit first tries an SQP in the jerks and T with
the Lagrangian's exact Hessian (:func:`timed.time_sqp`: the states eliminated, T's derivatives
exact, each step's QP over every node row linearised); Ipopt takes over where they do not
converge, and solves the rest. Ipopt (MUMPS) runs quiet with ``max_cpu_time`` from the
remaining budget, warm-started from the quintic; one solve at a time per process (a lock: MUMPS
is not thread-safe). Ipopt's status becomes a status: converged → the verifier decides;
infeasible → ``infeasible`` naming the constraint with the largest multiplier; CPU time →
``budget_exceeded``; other → ``solver_failed``, with Ipopt's status in ``details``.

**Between nodes** the output is the exact piecewise-cubic pose, sampled wherever asked; the
verifier checks it densely. Where a limit is exceeded between nodes, that limit is tightened by
the overshoot (plus 0.1 %) and the NLP solved again from its last solution, at most 4 rounds
(``details.round_log``); a plan that still breaks a limit is never ok. The overshoots are read
off the verifier's report of each round's answer (``BackendOutput.refine``): plan()'s one
verification of a motion serves both.

The package, one module per concern: :mod:`.options` (what a request may set),
:mod:`.model` (the core's kinematics and statics in CasADi), :mod:`.transcription` (the NLP),
:mod:`.active` and :mod:`.reduced` (the active-set SQP and its algebra), :mod:`.timed`
and :mod:`.step_qp` (min_time's SQP and its steps' QP), :mod:`.solvers`
(Ipopt and the others, chosen by ``options.solver``), :mod:`.cache`
(built NLPs per structure), :mod:`.sampler` (the solution as a motion) and :mod:`.backend` (the
rounds and the statuses). casadi is imported by the first NLP build, not by this package.
"""

from ..kit import TIGHTEN_MARGIN
from . import active, codegen, solvers, timed
from .active import ACTIVE_SET_BACKOFF, active_set, independent
from .backend import (
    MAX_ROUNDS,
    SCALES,
    OptimalBackend,
    nlp_for,
    solver_status,
    structure_key,
    tighten,
)
from .cache import CACHE, NlpCache
from .layout import params, warm_start
from .options import OBJECTIVES, SOLVERS, OptimalOptions
from .sampler import Motion
from .transcription import REG_ENERGY, REG_TIME, casadi

__all__ = [
    "ACTIVE_SET_BACKOFF",
    "CACHE",
    "MAX_ROUNDS",
    "OBJECTIVES",
    "REG_ENERGY",
    "REG_TIME",
    "SCALES",
    "SOLVERS",
    "TIGHTEN_MARGIN",
    "Motion",
    "NlpCache",
    "OptimalBackend",
    "OptimalOptions",
    "active",
    "active_set",
    "casadi",
    "codegen",
    "independent",
    "nlp_for",
    "params",
    "solver_status",
    "solvers",
    "structure_key",
    "tighten",
    "timed",
    "warm_start",
]
