"""Back-end ``ruckig``: jerk-limited, time-optimal posture transitions from any start state.

Ruckig plans in posture space: x = (ψ, θ, φ), plus (x, y, z) of the body when it translates
(the goal moves it or the start has a translational rate), from the request's start state —
pose, rates, accelerations (ω and ω̇ become Euler rates Ė, Ë) — to the goal **at rest** (the
API's goal is a pose; goal rates are not taken). A start at rest uses phase synchronisation,
so every posture coordinate moves in proportion and the body follows the same straight
(Euler-linear) path as the other back-ends; a moving start uses time synchronisation, so the
path may curve or overshoot — the shared verifier checks every sample, and a plan that leaves
the workspace is reported with the leg, joint and instant.

**Posture-space limits from the joint limits.** With the straight segment from start to goal
sampled at 11 poses, J_x = ∂q/∂x (the joint rates of unit posture rates, from the analytic
differential mapping), and weights w_i = |x_goal,i − x_start,i| + 0.6 s · |ẋ_start,i| (floored at
1e-6 of the largest): each coordinate's velocity, acceleration and jerk limit is c · w_i with

    c_v = min_j v_j / S_j,   c_a = 0.8 · min_j a_j / S_j,   c_j = 0.7 · min_j j_j / S_j,
    S_j = max over the samples of Σ_i |J_x,ji| w_i

(v_j from the velocity limit and the torque-speed line at the largest quasi-static torque on
the segment; the 20 % and 30 % reserves leave room for the velocity-product terms of q̈ and q⃛;
a joint that no coordinate moves, S_j = 0, bounds nothing). From rest, where phase
synchronisation moves every coordinate in proportion (ẋ = Δ ṡ, w = |Δ|), the sum's triangle
inequality is not needed: S_j = max |Q'_j| over the straight path's table (below), the joint's
rate per unit path speed, so that the binding joint sits exactly on its limit at c.
The result is then checked in joint space and each posture limit scaled
by the share of its joint limit used — down past a limit (to land just inside it), up while
every limit has room (aiming at 99 %, the middle of the band the search stops in) — until the
binding joint limit is used to 98–100 % (at most 8 rounds; the fastest plan within every limit is
kept; ``details`` gives the scale and rounds). The rounds read the profile on a coarse grid
(its phase boundaries from both sides and 64 intervals, :mod:`.shares`): from rest the joint
rates, exact jerks and torques off a table of the straight path (:mod:`.table`: phase
synchronisation keeps the body on it; one compiled pass, :mod:`.kernel`), whose torques at rest
also give the posture limits' quasi-static torques (the 11 poses are table points); from a
moving start a joint pass there, the jerk a central difference of the exact q̈. The chosen
profile is then checked once densely, by the verifier's report of it (``BackendOutput.refine``;
with the jerk against the default limit where none is given; ``details.dense_check``); should
that find a limit broken, the rounds run again with a joint pass on the verifier's grid each
(``details.coarse_rounds`` keeps the coarse ones). Below a fixed duration (the minimum squeezed
into it) that check is a joint pass of its own, on the verifier's grid. A joint jerk
limit applies where the request or robot gives one; without one the default is a_max / 0.05 s
per joint (the acceleration limit reached in 50 ms), stated in ``details.jerk_limit``.

Ruckig's intermediate-waypoint feature is never used: in the community build it sends the
waypoints to a remote service. Only ``Ruckig.calculate`` for one target state runs, offline.
The profile is evaluated in closed form (7 constant-jerk phases per coordinate, after its
brake pre-phase when the start exceeds the limits), vectorised over samples.
"""

from .backend import MAX_ROUNDS, USE_TARGET, RuckigBackend
from .limits import N_REGION, RESERVE, START_WEIGHT_S, posture_limits, region_torques, unit_rates
from .profile import Motion, Profile
from .shares import DEFAULT_JERK_RAMP_S, dense_ratios

__all__ = [
    "DEFAULT_JERK_RAMP_S",
    "MAX_ROUNDS",
    "N_REGION",
    "RESERVE",
    "START_WEIGHT_S",
    "USE_TARGET",
    "Motion",
    "Profile",
    "RuckigBackend",
    "dense_ratios",
    "posture_limits",
    "region_torques",
    "unit_rates",
]
