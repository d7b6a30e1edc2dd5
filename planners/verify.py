"""The one feasibility verifier shared by every back-end (docs/verifier.md).

It trusts nothing a back-end claims beyond the sampled body motion and joint motion (q, q̇, q̈):
reachability comes from IK of the pose, foot drift from replaying q through FK and the pose,
torques from the body's Newton–Euler wrench at q (through the trajectory's own foot forces when
it carries them, after checking their balance and friction cone; else through the minimum-norm
distribution), and q̇, q̈ must agree with the numerical derivatives of q, q̇
(consistency), so that no velocity can be reported that does not belong to its positions.
Checks run densely at every sample; a sample whose value is NaN counts as failing.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .consistency import VerifyOptions, consistency
from .engines import kernel_arrays
from .errors import FieldError
from .kinematics import IK_REASON_TEXT, IKReason
from .limits import Limits
from .report import (
    CHECKS,
    RATE_CHECKS,
    TORQUE_MODELS,
    Check,
    CheckOutcome,
    CheckResult,
    FeasibilityReport,
    ReportBuilder,
    StageClock,
    WorstCase,
)
from .robot import GRAVITY, Robot
from .servo import commands_of, servo_for, servo_ranges
from .stack3 import cross3
from .stance import Stance
from .statics import body_wrench
from .trajectory import Trajectory
from .vendor import to_vendor
from .verify_legs import leg_quantities

__all__ = [
    "CHECKS",
    "RATE_CHECKS",
    "Check",
    "CheckOutcome",
    "CheckResult",
    "FeasibilityReport",
    "VerifyOptions",
    "WorstCase",
    "rate_check",
    "rate_ratio",
    "torque_speed_check",
    "torque_speed_ratio",
    "verify",
]


def verify(
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    limits: Limits | None = None,
    options: VerifyOptions | None = None,
    *,
    timings: dict[str, float] | None = None,
    engine: str = "compiled",
) -> FeasibilityReport:
    """Check ``traj`` densely against ``limits`` (default: the robot's). Never raises for an
    infeasible trajectory; raises :class:`FieldError` only when ``traj`` does not match
    ``stance``. Checks come in :data:`CHECKS` order. A ``timings`` dict receives the seconds
    of each stage (the per-leg pass, then each check), for ``bench/bench_plan.py``. ``engine``
    chooses the form of the per-leg pass (:func:`planners.verify_legs.leg_quantities`), of
    the scan of each check's ratios (:meth:`~planners.report.ReportBuilder.from_ratio`) and of
    the checks with a compiled pass of their own (the rate checks', the consistency check's);
    both give the same report."""
    if traj.support != stance.support:
        raise FieldError(
            ("stance", "support"),
            f"trajectory support {list(traj.support)} differs from stance {list(stance.support)}",
        )
    clock = StageClock(timings)
    lim = limits or Limits.from_robot(robot)
    opt = options or VerifyOptions()
    ctx = ReportBuilder(traj.t, traj.support, engine)
    idx = stance.leg_index
    legs = leg_quantities(robot, stance, traj, engine)
    model = "min_norm" if traj.foot_forces is None else "foot_forces"
    clock.lap("per-leg pass")
    checks = [
        clock("reachability", _reachability(ctx, legs.reason, traj)),
        clock("joint_position", _joint_position(ctx, traj.q, lim.q_min[idx], lim.q_max[idx])),
        clock("servo_range", servo_range(ctx, robot, traj)),
        *clock("rates", _rate_checks(ctx, traj, lim, legs.tau, model)),
        clock("singularity", _singularity(ctx, legs.manipulability, lim.manipulability_floor)),
        clock(
            "stability",
            _stability(ctx, stance.stability_margin(legs.com), lim.min_stability_margin),
        ),
        clock("foot_drift", _foot_drift(ctx, legs.drift, lim.foot_drift_tol)),
        clock(
            "consistency",
            consistency(ctx, traj.t, traj.q, traj.qd, traj.qdd, lim, opt, traj.breaks),
        ),
        *clock("forces", _force_checks(ctx, robot, stance, traj, legs.com, lim, opt)),
    ]
    feasible = all(c.passed for c in checks)
    return FeasibilityReport(feasible, tuple(checks), legs.min_normal_force, torque_model=model)


def _reachability(ctx: ReportBuilder, reason: np.ndarray, traj: Trajectory) -> CheckResult:
    """Reachability of the pose itself, from IK (not from the back-end's q): ``reason (n, m)``."""
    unreach = (reason != IKReason.OK).astype(float)
    check = ctx.from_ratio(
        Check.REACHABILITY,
        2.0 * unreach,
        unreach,
        np.zeros(1),
        -unreach,
        "every support foot reachable by IK, links clear of the body (value 1 = not)",
    )
    return _with_reason(check, reason, traj.support, traj.t)


def _joint_position(
    ctx: ReportBuilder, q: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> CheckResult:
    """``q (n, m, 3)`` within ``[lo, hi] (m, 3)``; the ratio is the distance from the range's
    centre over its half width."""
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    detail = "q_min ≤ q ≤ q_max per leg and joint, rad"
    if ctx.compiled and q.ndim == 3:  # the ratios scanned as they are made
        from .report_kernel import RANGE, scan

        flat, mid_, half_ = kernel_arrays(q.reshape(len(q), -1), mid.ravel(), half.ravel())
        found = scan(RANGE, flat, flat, mid_, half_)
        i, c = found[0], found[0] % flat.shape[1]
        v, low, high = flat.flat[i], lo.flat[c], hi.flat[c]
        near = low if v - low < high - v else high
        margin = np.minimum(v - low, high - v)
        return ctx.from_scan(
            Check.JOINT_POSITION, q.shape, found, float(v), float(near), float(margin), detail
        )
    near = np.where(q - lo < hi - q, lo, hi)
    margin = np.minimum(q - lo, hi - q)
    return ctx.from_ratio(Check.JOINT_POSITION, np.abs(q - mid) / half, q, near, margin, detail)


def servo_range(ctx: ReportBuilder, robot: Robot, traj: Trajectory) -> CheckResult:
    """Every commanded position within its servo's range, in the servo's units after rounding
    (:mod:`planners.servo`); skipped without servo models. The ratio is the distance from the
    range's centre over its half width; joints with no servo are not checked."""
    names = [n for n in traj.joint_names if servo_for(robot.servos, n) is not None]
    n = len(ctx.t)
    if not names:
        return CheckResult(Check.SERVO_RANGE, "skipped", n_samples=n, detail="no servo models")
    q = traj.q.reshape(n, -1)
    cols = [traj.joint_names.index(name) for name in names]
    cmd = np.rint(
        commands_of(to_vendor(q[:, cols], robot.joint_zero, names), robot.servos or {}, names)
    )
    lo, hi = servo_ranges(robot.servos or {}, names)
    ratio = np.zeros_like(q)
    value, limit, margin = np.zeros_like(q), np.zeros_like(q), np.ones_like(q)
    ratio[:, cols] = np.abs(cmd - (lo + hi) / 2) / ((hi - lo) / 2)
    value[:, cols] = cmd
    limit[:, cols] = np.where(cmd - lo < hi - cmd, lo, hi)
    margin[:, cols] = np.minimum(cmd - lo, hi - cmd)
    shape = traj.q.shape
    return ctx.from_ratio(
        Check.SERVO_RANGE,
        ratio.reshape(shape),
        value.reshape(shape),
        limit.reshape(shape),
        margin.reshape(shape),
        f"servo commands within their range after rounding, {len(names)} joints with servos",
    )


def rate_ratio(value: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Share of the limit used, ``|value| / limit`` (> 1 violated; NaN stays NaN)."""
    return np.abs(value) / limit


def torque_speed_ratio(tau: np.ndarray, qd: np.ndarray, lim: Limits) -> np.ndarray:
    """Share used of the torque-speed line's capacity τ_stall (1 − |q̇| / ω_no_load) (inf where
    the capacity is gone)."""
    capacity = lim.tau_stall * (1.0 - np.abs(qd) / lim.omega_no_load)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(capacity > 0, np.abs(tau) / capacity, np.inf)


def rate_check(
    ctx: ReportBuilder, name: Check, value: np.ndarray, limit: np.ndarray, unit: str
) -> CheckResult:
    """``|value| ≤ limit`` per joint (``value (n, m, 3)``, ``limit (3,)``); skipped without a
    finite limit."""
    if not np.isfinite(limit).any():
        return CheckResult(name, "skipped", n_samples=len(ctx.t), detail="no limit given")
    detail = f"|value| ≤ limit, {unit}"
    if ctx.compiled and value.ndim == 3:  # the ratios scanned as they are made
        from .report_kernel import RATE, scan

        flat, per_col = kernel_arrays(value.reshape(len(value), -1), np.tile(limit, value.shape[1]))
        found = scan(RATE, flat, flat, per_col, per_col)
        v, cap = float(flat.flat[found[0]]), float(per_col[found[0] % len(per_col)])
        return ctx.from_scan(name, value.shape, found, v, cap, cap - abs(v), detail)
    a = np.abs(value)
    return ctx.from_ratio(name, rate_ratio(value, limit), value, limit, limit - a, detail)


def torque_speed_check(
    ctx: ReportBuilder, tau: np.ndarray, qd: np.ndarray, lim: Limits
) -> CheckResult:
    """``|τ| ≤ τ_stall (1 − |q̇| / ω_no_load)`` per joint; skipped without the curve."""
    if not np.isfinite(lim.omega_no_load).any():
        return CheckResult(
            Check.TORQUE_SPEED, "skipped", n_samples=len(ctx.t), detail="no torque-speed curve"
        )
    detail = "|τ| ≤ τ_stall (1 − |q̇| / ω_no_load), N·m"
    if ctx.compiled and tau.ndim == 3:  # the ratios scanned as they are made
        from .report_kernel import TORQUE_SPEED, scan

        n = len(tau)
        m = tau.shape[1]
        qd2, tau2, stall, w0 = kernel_arrays(
            qd.reshape(n, -1), tau.reshape(n, -1), np.tile(lim.tau_stall, m),
            np.tile(lim.omega_no_load, m),
        )  # fmt: skip
        found = scan(TORQUE_SPEED, qd2, tau2, stall, w0)
        i, j = found[0], found[0] % len(stall)
        cap = float(stall[j] * (1.0 - abs(qd2.flat[i]) / w0[j]))
        t_i = float(tau2.flat[i])
        return ctx.from_scan(Check.TORQUE_SPEED, tau.shape, found, t_i, cap, cap - abs(t_i), detail)
    capacity = lim.tau_stall * (1.0 - np.abs(qd) / lim.omega_no_load)
    margin = capacity - np.abs(tau)
    ratio = torque_speed_ratio(tau, qd, lim)
    return ctx.from_ratio(Check.TORQUE_SPEED, ratio, tau, capacity, margin, detail)


def _rate_checks(
    ctx: ReportBuilder, traj: Trajectory, lim: Limits, tau: np.ndarray, model: str
) -> list[CheckResult]:
    """Joint velocity, acceleration, jerk (numerical, from q̈), torque and torque-speed."""
    t, qdd = traj.t, traj.qdd
    if np.isfinite(lim.jerk).any() and len(t) >= 3:
        jerk = np.gradient(qdd, t, axis=0, edge_order=2)  # 2nd order at the ends too
        jerk_check = rate_check(ctx, Check.JOINT_JERK, jerk, lim.jerk, "rad/s³ (numerical, from q̈)")
    else:
        jerk_check = CheckResult(
            Check.JOINT_JERK, "skipped", n_samples=len(t), detail="no jerk limit given"
        )
    return [
        rate_check(ctx, Check.JOINT_VELOCITY, traj.qd, lim.velocity, "rad/s"),
        rate_check(ctx, Check.JOINT_ACCELERATION, qdd, lim.acceleration, "rad/s²"),
        jerk_check,
        rate_check(ctx, Check.JOINT_TORQUE, tau, lim.torque, f"N·m ({TORQUE_MODELS[model]})"),
        torque_speed_check(ctx, tau, traj.qd, lim),
    ]


def _singularity(ctx: ReportBuilder, w: np.ndarray, floor: float) -> CheckResult:
    """Normalised manipulability ``w (n, m)`` above its floor."""
    return ctx.from_ratio(
        Check.SINGULARITY,
        _floor_ratio(w, floor),
        w,
        np.full(1, floor),
        w - floor,
        "normalised manipulability (r / Σl) |sin θ3| ≥ floor",
    )


def _stability(ctx: ReportBuilder, margin: np.ndarray, m_min: float) -> CheckResult:
    """Signed CoM margin ``(n,)`` (m) above the minimum."""
    return ctx.from_ratio(
        Check.STABILITY,
        _floor_ratio(margin, m_min),
        margin,
        np.full(1, m_min),
        margin - m_min,
        "signed CoM margin in the support polygon ≥ minimum, m",
    )


def _foot_drift(ctx: ReportBuilder, drift: np.ndarray, tol: float) -> CheckResult:
    """FK replay of q through the pose: how far each planted foot moves, ``drift (n, m)`` m."""
    return ctx.from_ratio(
        Check.FOOT_DRIFT,
        drift / tol,
        drift,
        np.full(1, tol),
        tol - drift,
        "FK replay of q and the pose: planted feet move ≤ tolerance, m",
    )


def _force_checks(
    ctx: ReportBuilder,
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    com: np.ndarray,
    lim: Limits,
    opt: VerifyOptions,
) -> list[CheckResult]:
    """Planned foot forces ``(n, m, 3)``: do they supply the body's wrench (force and moment
    about the CoM, residual within ``balance_rtol`` of m g, and of m g ℓ with ℓ the feet's
    largest distance from their centroid), and does each stay in its friction cone,
    |f_t| ≤ μ f_z (f_z ≥ 0 follows; an unloaded foot, f = 0, passes)?"""
    n, forces = len(ctx.t), traj.foot_forces
    if forces is None:
        why = "the plan carries no foot forces (torques from the minimum-norm distribution)"
        return [
            CheckResult(c, "skipped", n_samples=n, detail=why)
            for c in (Check.FORCE_BALANCE, Check.FRICTION_CONE)
        ]
    F, M = body_wrench(robot, traj.R, traj.acceleration, traj.omega, traj.omega_dot)
    feet = stance.feet_world
    weight = robot.mass * GRAVITY
    ell = float(np.max(np.linalg.norm(feet - feet.mean(axis=0), axis=1)))
    res_f = np.linalg.norm(forces.sum(axis=1) - F, axis=-1)
    res_m = np.linalg.norm(cross3(feet[None] - com[:, None, :], forces).sum(axis=1) - M, axis=-1)
    tol_f, tol_m = opt.balance_rtol * weight, opt.balance_rtol * weight * ell
    use_f = res_f / tol_f >= res_m / tol_m
    ratio = np.maximum(res_f / tol_f, res_m / tol_m)
    value = np.where(use_f, res_f, res_m)
    limit = np.where(use_f, tol_f, tol_m)
    balance = ctx.from_ratio(
        Check.FORCE_BALANCE,
        ratio,
        value,
        limit,
        limit - value,
        "Σ f = m (c̈ + g ẑ) and Σ (P − c) × f = I ω̇ + ω × I ω: residual N (or N·m) within "
        f"{opt.balance_rtol:g} of m g (m g ℓ)",
    )
    fz = forces[..., 2]
    ft = np.linalg.norm(forces[..., :2], axis=-1)
    cap = lim.friction * fz
    with np.errstate(divide="ignore", invalid="ignore"):
        cone = np.where(
            fz > 0, ft / np.where(fz > 0, cap, 1.0), np.where((ft == 0) & (fz == 0), 0.0, np.inf)
        )
    friction = ctx.from_ratio(
        Check.FRICTION_CONE,
        cone,
        ft,
        cap,
        cap - ft,
        f"tangential force ≤ μ × normal force (μ = {lim.friction:g}, a foot must push), N",
    )
    return [balance, friction]


def _with_reason(
    check: CheckResult, reason: np.ndarray, support: tuple[str, ...], t: np.ndarray
) -> CheckResult:
    """Name every leg that fails and why (too far, body clearance, …), in the order they first
    fail. ``reason (n, m)`` IK codes."""
    if check.status != "failed":
        return check
    found = []  # (first sample, leg, code): a few per leg at most
    for li in range(reason.shape[1]):
        for code in np.unique(reason[:, li]):
            if code:
                found.append((int(np.argmax(reason[:, li] == code)), li, int(code)))
    why = [
        f"{support[li]} {IK_REASON_TEXT[IKReason(code)]} from t = {t[k]:.4f} s"
        for k, li, code in sorted(found)
    ]
    return replace(check, detail=f"{check.detail}; " + "; ".join(why))


def _floor_ratio(value: np.ndarray, floor: float) -> np.ndarray:
    """A ratio that exceeds 1 exactly when ``value < floor``: floor / value for a positive floor
    (inf when value ≤ 0); for a floor ≤ 0, 1 + (floor − value) / 1 mm."""
    if floor > 0:
        with np.errstate(divide="ignore"):
            return np.where(value > 0, floor / np.maximum(value, 1e-300), np.inf)
    return 1.0 + (floor - value) / 1e-3
