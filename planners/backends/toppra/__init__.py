"""Back-end ``toppra``: time-optimal reparameterisation (TOPP-RA) of the straight posture path.

The path is the one the quintic follows (Euler-linear or geodesic, with translation), σ ∈ [0, 1].
toppra gets the **exact** joint path of the support legs — q(σ), q'(σ), q''(σ) from the
project's IK and analytic differential mapping — through :class:`JointPath`, a subclass of its
``AbstractGeometricPath``; no spline is fitted through samples.

Constraints, per support joint: |q̇| ≤ v_max, |q̈| ≤ a_max (toppra's interpolation
discretisation), and on the Newton–Euler torques, which are affine in (u, x) = (s̈, ṡ²),
τ = τ0 + τ_s̈ u + τ_ṡ² x, the torque limit |τ| ≤ τ_max and the torque-speed line
|τ| + κ √x ≤ τ_stall (κ = τ_stall |q'| / ω0), as one of toppra's canonical linear constraints
(collocation). √x is not linear: it is replaced by its tangent at a reference x_r,
(x + x_r) / (2 √x_r) ≥ √x — conservative everywhere, exact at x_r. The first x_r is the profile
of the velocity limit and the torque-speed line at rest; each round then re-linearises at the
profile just found, which stays feasible, so T only shrinks; rounds stop when T changes by less
than 1e-4 (``details.round_log``). A jerk limit
cannot be honoured by TOPP-RA: a request with one is refused (:class:`FieldError` on
``limits.jerk``).

Output: toppra's gridpoint profile ṡ_i, with constant path acceleration on each segment, is
evaluated in closed form per segment and vectorised over samples (s(t), ṡ, s̈), and the joints
come from the exact path: q = Q(s), q̇ = Q' ṡ, q̈ = Q'' ṡ² + Q' s̈. The path acceleration steps
at the gridpoints, so the motion declares those instants as ``breaks`` for the verifier.

Never over a limit: between gridpoints toppra's constraints are not enforced, so the rate
limits are checked on the verifier's own grid and, where one is exceeded, that limit is
tightened by the measured overshoot (plus 0.1 %, the kit's one rule) and the path solved again,
a bounded number of rounds within the budget; ``details`` gives the rounds and the final
scales. The check is the verifier's report of each round's answer (``BackendOutput.refine``);
with a fixed duration, whose answer is the optimum scaled, the back-end checks each round's
optimal profile itself (:func:`profile_ratios`, the verifier's ratio functions on its grid). Every
limit starts 2e-5 tighter than given, the usual overshoot between gridpoints, so that one round
mostly does.

A motion from rest that its limits allow in under 1 µs (joints moving by ~1e-12 rad or less,
where TOPP-RA's numbers fail) is planned in MIN_T at constant path acceleration and
deceleration without TOPP-RA (``details.tiny_motion``).

Gridpoints: ``options.gridpoints`` stages (default 200), uniform in σ (toppra's own proposal
calls the path once per candidate point in Python, which costs more than the whole solve).
"""

from .backend import (
    DEFAULT_GRIDPOINTS,
    MAX_ROUNDS,
    PRE_TIGHTEN,
    ToppraBackend,
    ToppraOptions,
    profile_ratios,
)
from .path import JointPath, Profile, joint_path, torque_constraint_class

__all__ = [
    "DEFAULT_GRIDPOINTS",
    "MAX_ROUNDS",
    "PRE_TIGHTEN",
    "JointPath",
    "Profile",
    "ToppraBackend",
    "ToppraOptions",
    "joint_path",
    "profile_ratios",
    "torque_constraint_class",
]
