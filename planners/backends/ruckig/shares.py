"""The shares of the joint limits a ruckig profile uses, as the scaling rounds read them (the
package docstring has the rounds): densely on the verifier's grid (:func:`dense_ratios`), on a
round's coarse grid by a joint pass (:func:`coarse_ratios`, a moving start) or off the straight
path's table (:func:`table_ratios`, from rest)."""

from __future__ import annotations

import numpy as np

from ... import engines
from ...limits import Limits
from ...memo import derived
from ...planning import PlanningProblem, verification_grid
from ..kit import INF, capped, rate_ratios
from .profile import Motion, Profile
from .table import BEFORE, IN_PROPORTION, N_ROUND, PathTable, round_grid

DEFAULT_JERK_RAMP_S = 0.05  # no jerk limit given: a_max reached in 50 ms
JERK_STEP_S = 1e-6  # a coarse round's central difference of q̈ in time


def dense_ratios(problem: PlanningProblem, profile: Profile, d: int) -> dict[str, float] | None:
    """Worst share used of the joint velocity, acceleration and jerk limits on the verifier's
    grid, by the verifier's own checks (:func:`planners.backends.kit.rate_ratios`); None when a
    foot is out of reach somewhere (the joint motion is undefined there). One joint pass: its
    Jacobian serves the torques in motion and at rest, both from one support-torque pass."""
    return mapped_ratios(problem, profile, d, verification_grid(profile.duration))


def coarse_ratios(
    problem: PlanningProblem, profile: Profile, d: int, engine: str = "compiled"
) -> dict[str, float] | None:
    """:func:`dense_ratios` on a round's coarse grid (:func:`~.table.round_grid`), the joint
    jerk the central difference in time of the exact q̈ over ±:data:`JERK_STEP_S` (one joint
    pass of the grid and both its neighbours); ``engine``: the shares by one compiled pass
    (:func:`.kernel.rate_peaks`) or by :func:`joint_ratios`, the same from both."""
    return mapped_ratios(problem, profile, d, round_grid(profile), exact_jerk=True, engine=engine)


def mapped_ratios(
    problem: PlanningProblem,
    profile: Profile,
    d: int,
    t: np.ndarray,
    exact_jerk: bool = False,
    engine: str = "numpy",
) -> dict[str, float] | None:
    """The shares on grid ``t (n,)`` by a joint pass (:func:`dense_ratios`), the jerk numerical
    from q̈ on ``t`` as the verifier's or, with ``exact_jerk``, from q̈ ±:data:`JERK_STEP_S`
    around each sample (within [0, T], in the same pass); ``engine`` as for
    :func:`coarse_ratios` (with ``exact_jerk``)."""
    from ...statics import support_torques

    if exact_jerk:
        lo = np.maximum(t - JERK_STEP_S, 0.0)
        hi = np.minimum(t + JERK_STEP_S, profile.duration)
        grid = np.unique(np.concatenate([t, lo, hi]))
        at, at_lo, at_hi = (np.searchsorted(grid, a) for a in (t, lo, hi))
        t = grid
    mm = Motion(problem, profile, d).mapped(t)
    full = mm.trajectory
    if not (np.isfinite(full.qd).all() and np.isfinite(full.qdd).all()):
        return None
    traj, J, qddd = full, mm.jacobian, None
    if exact_jerk:
        qddd = (full.qdd[at_hi] - full.qdd[at_lo]) / (hi - lo)[:, None, None]
        traj, J = full.take(at), mm.jacobian[at]
    still = np.zeros_like(traj.acceleration)
    tau, tau0 = support_torques(  # in motion and at rest, stacked: one pass
        problem.robot,
        problem.stance.feet_world,
        traj.position,
        traj.R,
        J,
        np.concatenate([traj.acceleration, still]),
        np.concatenate([traj.omega, still]),
        np.concatenate([traj.omega_dot, still]),
    ).reshape((2, *traj.qd.shape))
    if qddd is not None and engines.compiled(engine):
        from .kernel import rate_peaks

        peaks = np.empty(6)
        lim = problem.limits
        qd, qdd, jerk, tau, tau0 = engines.kernel_arrays(traj.qd, traj.qdd, qddd, tau, tau0)
        rate_peaks(qd, qdd, jerk, tau, tau0, _limits(lim), peaks)
        return peak_ratios(lim, peaks)
    return joint_ratios(problem, traj.t, traj.qd, traj.qdd, tau, tau0, qddd)


def table_ratios(
    table: PathTable,
    problem: PlanningProblem,
    profile: Profile,
    d: int,
    engine: str = "compiled",
) -> dict[str, float] | None:
    """:func:`dense_ratios` from the straight path's table on a round's coarse grid, with the
    exact jerk (:mod:`.table`; the profile mapped exactly where it leaves the straight line).
    ``engine``: ``"compiled"`` reads the peaks in one pass (:mod:`.kernel`), ``"numpy"`` by
    :meth:`~.table.PathTable.rates_at` and :func:`joint_ratios`; both give the same shares."""
    if not engines.compiled(engine):
        t = round_grid(profile)
        on = table.line(profile, t)
        if on is None:
            return dense_ratios(problem, profile, d)
        qd, qdd, qddd, tau, tau0 = table.rates_at(*on)
        if not (np.isfinite(qd).all() and np.isfinite(qdd).all()):
            return None
        return joint_ratios(problem, t, qd, qdd, tau, tau0, qddd)
    from .kernel import round_times, table_round

    lim = problem.limits
    peaks = np.empty(6)
    pr = profile
    t0, j, p, v, a, x0, delta, rows = engines.kernel_arrays(
        pr.t0, pr.j, pr.p, pr.v, pr.a, table.x0, table.delta, table.rows
    )
    t = round_times(t0, pr.duration, N_ROUND, BEFORE)
    code = table_round(
        t, t0, j, p, v, a, x0, delta, table.k, IN_PROPORTION, rows, _limits(lim), peaks
    )
    if code == 1:  # off the straight line: mapped exactly
        return dense_ratios(problem, profile, d)
    return None if code == 2 else peak_ratios(lim, peaks)


def _limits(lim: Limits) -> np.ndarray:
    """The kernels' limits ``(6, 3)`` per joint type: velocity, acceleration, the rounds' jerk
    limit, torque, stall torque, no-load speed (made once per limits: they are immutable)."""
    return _kernel_limits(lim)[0]


def _kernel_limits(lim: Limits) -> tuple[np.ndarray, tuple[bool, ...]]:
    """:func:`_limits` and which of its six rows have a finite entry, kept with ``lim``."""

    def make() -> tuple[np.ndarray, tuple[bool, ...]]:
        rows = [lim.velocity, lim.acceleration, jerk_limit(lim), lim.torque, lim.tau_stall]
        table = np.array([*rows, lim.omega_no_load])
        return table, tuple(bool(np.isfinite(r).any()) for r in table)

    return derived(lim, "ruckig.kernel_limits", make)


def jerk_limit(lim: Limits) -> np.ndarray:
    """The joint jerk limit the rounds keep to: the given one, else a_max / 0.05 s."""
    return lim.jerk if np.isfinite(lim.jerk).all() else lim.acceleration / DEFAULT_JERK_RAMP_S


def peak_ratios(lim: Limits, peaks: np.ndarray) -> dict[str, float]:
    """:func:`joint_ratios` from the peaks of :func:`.kernel.table_peaks` or
    :func:`.kernel.rate_peaks` ``(6,)``."""
    finite = _kernel_limits(lim)[1]
    worst = peaks.tolist()
    ratios = {
        k: capped(worst[i]) if finite[i] else 0.0
        for i, k in enumerate(("velocity", "acceleration", "jerk"))
    }
    if finite[3]:  # a torque limit
        ratios["acceleration"] = max(ratios["acceleration"], min(worst[5], INF))
    if finite[5]:  # a no-load speed: the torque-speed line
        ratios["velocity"] = max(ratios["velocity"], capped(worst[4]))
    return ratios


def joint_ratios(
    problem: PlanningProblem,
    t: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    tau: np.ndarray,
    tau0: np.ndarray,
    qddd: np.ndarray | None = None,
) -> dict[str, float]:
    """The shares of the velocity, acceleration and jerk scales from joint rates and torques
    ``(n, m, 3)`` on grid ``t``, ``tau0`` the torques at rest at the same poses (the jerk
    ``qddd`` where the caller has it, else numerical from q̈ as the verifier's).

    The torque-speed line counts against the velocity scale. The torque limit counts against
    the acceleration scale as the share its dynamic part uses of the room left at rest,
    (|τ| − |τ0|) / (τ_max − |τ0|), which is ≤ 1 exactly when |τ| ≤ τ_max and scales with the
    body's accelerations."""
    lim = problem.limits
    r = rate_ratios(t, qd, qdd, tau, lim, jerk_limit=jerk_limit(lim), qddd=qddd)
    ratios = {k: r.get(k, 0.0) for k in ("velocity", "acceleration", "jerk")}
    if "torque" in r:
        n, m = len(t), problem.stance.n
        rest = np.abs(tau0).reshape(n, -1)
        room = np.tile(lim.torque, m) - rest
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(
                room > 0, np.maximum(np.abs(tau).reshape(n, -1) - rest, 0.0) / room, np.inf
            )
        ratios["acceleration"] = max(ratios["acceleration"], min(float(np.nanmax(share)), INF))
    if "torque_speed" in r:
        ratios["velocity"] = max(ratios["velocity"], r["torque_speed"])
    return ratios
