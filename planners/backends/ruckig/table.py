"""The straight path's joint derivatives and torque terms, tabulated once per solve for the
scaling rounds from rest.

From rest Ruckig synchronises the phases, so every posture coordinate moves in proportion,
x(t) = x0 + s(t) Δ, along the straight path the other back-ends use. A round then needs only
s, ṡ, s̈, s⃛ on a coarse grid (:func:`round_grid`: every phase boundary, from both sides, and
:data:`N_ROUND` intervals): q̇ = Q' ṡ, q̈ = Q' s̈ + Q'' ṡ², q⃛ = Q' s⃛ + 3 Q'' ṡ s̈ + Q''' ṡ³ and
τ = τ0 + τ_s̈ s̈ + τ_ṡ² ṡ² (the kit's :class:`~planners.backends.kit.PathDerivatives`, Q''' their
central difference along s, linearly interpolated from :data:`N_TABLE` path points) instead of
a joint pass on the verifier's grid per round. The jerk is exact here; the verifier's is the
numerical derivative of q̈ on its grid, which averages it across a phase boundary. The profile
the rounds choose is then checked once on the verifier's grid, by the verifier's report of it
(or, squeezed into a fixed duration, by a joint pass), so the table and the coarse grid only
steer the search; they never decide a plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...paths import unit_grid
from ...planning import PlanningProblem
from ..kit import PathDerivatives, PostureEnds, path_derivatives, straight_path
from .limits import N_REGION
from .profile import Profile

N_TABLE = 51  # path points: linear interpolation errs by ≤ 2e-4 of a rate there
REGION_STEP = (N_TABLE - 1) // (N_REGION - 1)  # the N_REGION poses of limits.py are table points
IN_PROPORTION = 1e-9  # relative: a profile further off the straight line is mapped exactly
N_ROUND = 64  # a round's uniform intervals, besides the profile's phase boundaries
BEFORE = 1e-9  # relative: a boundary's other side, in the phase that ends there

Rates = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PathTable:
    x0: np.ndarray  # (d,) the start's posture coordinates
    delta: np.ndarray  # (d,) goal − start
    k: int  # the coordinate that moves most: s is read from it
    rows: np.ndarray  # (N_TABLE, 6, m, 3) at N_TABLE evenly spaced s in [0, 1]: Q', Q'', Q''',
    # the torques at rest (N·m), their s̈ term and their ṡ² term, interpolated together

    @property
    def tau(self) -> np.ndarray:
        """The torques at rest ``(N_TABLE, m, 3)``, N·m."""
        return self.rows[:, 3]

    @classmethod
    def of(cls, problem: PlanningProblem, ends: PostureEnds) -> PathTable | None:
        """The table of the straight path from rest, or None for a null move."""
        delta = ends.x1 - ends.x0
        k = int(np.argmax(np.abs(delta)))
        if delta[k] == 0:
            return None
        s = unit_grid(N_TABLE)
        p: PathDerivatives = path_derivatives(problem, straight_path(problem), s)
        if p.tau_sdd is None or p.tau_sd2 is None:  # pragma: no cover - always made
            raise TypeError("the path derivatives came without their torque terms")
        d3 = np.gradient(p.d2, s[1] - s[0], axis=0, edge_order=2)  # Q''', second order
        rows = np.stack([p.d1, p.d2, d3, p.tau, p.tau_sdd, p.tau_sd2], axis=1)
        return cls(ends.x0, delta, k, rows)

    def region_torques(self) -> np.ndarray:
        """:func:`~planners.backends.ruckig.limits.region_torques` from the table: the largest
        |τ| at rest per joint ``(dof,)`` over the same N_REGION poses, N·m."""
        tau = np.abs(self.tau[::REGION_STEP])
        return np.nanmax(tau.reshape(len(tau), -1), axis=0)

    def path_rates(self) -> np.ndarray:
        """The joint rates per unit path speed Q' ``(N_TABLE, dof)`` at the table's points."""
        return self.rows[:, 0].reshape(N_TABLE, -1)

    def line(
        self, profile: Profile, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The path point s and its rates ṡ, s̈, s⃛ ``(n,)`` of the profile at times ``t (n,)``;
        None when the profile leaves the straight line."""
        x, xd, xdd, xddd = profile.states(t)
        k, dk = self.k, self.delta[self.k]
        s = (x[:, k] - self.x0[k]) / dk
        off = np.abs(x - (self.x0 + s[:, None] * self.delta)).max()
        if not off <= IN_PROPORTION * np.abs(self.delta).max():
            return None
        return s, xd[:, k] / dk, xdd[:, k] / dk, xddd[:, k] / dk

    def rates_at(self, s: np.ndarray, sd: np.ndarray, sdd: np.ndarray, sddd: np.ndarray) -> Rates:
        """q̇, q̈, q⃛, τ and the torque at rest τ0 ``(n, m, 3)`` at path points ``s`` with rates
        ``sd, sdd, sddd`` ``(n,)`` (:meth:`line` gives them for a profile's times)."""
        sd, sdd, sddd = (a[:, None, None] for a in (sd, sdd, sddd))
        u = np.clip(s, 0.0, 1.0) * (N_TABLE - 1)
        i = np.minimum(u.astype(np.intp), N_TABLE - 2)
        w = (u - i)[:, None, None, None]
        d1, d2, d3, tau0, tau_sdd, tau_sd2 = np.moveaxis(
            (1.0 - w) * self.rows[i] + w * self.rows[i + 1], 1, 0
        )  # one interpolation of the six rows
        sd2 = sd * sd
        qd = d1 * sd
        qdd = d1 * sdd + d2 * sd2
        qddd = d1 * sddd + 3.0 * d2 * sd * sdd + d3 * sd2 * sd
        tau = tau0 + tau_sdd * sdd + tau_sd2 * sd2
        return qd, qdd, qddd, tau, tau0


def round_grid(profile: Profile) -> np.ndarray:
    """A scaling round's sample times ``(n,)``, increasing: :data:`N_ROUND` uniform intervals
    on [0, T] and every phase boundary inside, also just before it, so that each constant-jerk
    phase is seen at both of its ends (where the posture rates and accelerations peak)."""
    T = profile.duration
    b = profile.t0[(profile.t0 > 0.0) & (profile.t0 < T)]
    return np.unique(np.concatenate([np.linspace(0.0, T, N_ROUND + 1), b, b * (1.0 - BEFORE)]))
