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

from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from .kinematics import (
    IK_REASON_TEXT,
    IKReason,
    cross3,
    fk_from_trig,
    ik,
    jacobian_from_trig,
    leg_trig,
    normalised_manipulability,
)
from .limits import Limits
from .pose import feet_hip_from_pose, rotate
from .robot import GRAVITY, JOINT_NAMES, Robot
from .stance import Stance
from .statics import body_wrench, foot_forces_min_norm, joint_torques
from .trajectory import Trajectory

CHECKS: tuple[str, ...] = (
    "reachability",
    "joint_position",
    "joint_velocity",
    "joint_acceleration",
    "joint_jerk",
    "joint_torque",
    "torque_speed",
    "singularity",
    "stability",
    "foot_drift",
    "consistency",
    "force_balance",
    "friction_cone",
)
TORQUE_MODELS = {
    "min_norm": "Newton–Euler wrench, minimum-norm foot forces",
    "foot_forces": "Newton–Euler wrench, the plan's foot forces",
}
Status = Literal["passed", "failed", "skipped"]


@dataclass(frozen=True)
class WorstCase:
    """Where a check is closest to (or furthest past) its limit.

    ``margin`` is the slack (limit side minus value; negative = violated) and ``ratio`` how much of
    the limit is used (> 1 = violated); for two-sided position limits, the ratio is the distance
    from the range's centre over its half width.
    """

    time: float
    sample: int
    value: float
    limit: float
    margin: float
    ratio: float
    leg: str | None = None
    joint: str | None = None  # full name, e.g. "RF.femur"


@dataclass(frozen=True)
class CheckResult:
    name: str
    status: Status
    worst: WorstCase | None = None
    n_failed: int = 0  # samples with at least one failure
    n_samples: int = 0
    first_failure_time: float | None = None
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.status != "failed"


@dataclass(frozen=True)
class FeasibilityReport:
    feasible: bool
    checks: tuple[CheckResult, ...]
    min_normal_force: float = field(default=float("nan"))  # N, smallest foot normal force
    torque_model: str = "min_norm"  # which foot forces gave the torques (TORQUE_MODELS)

    def __getitem__(self, name: str) -> CheckResult:
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check named {name!r}; checks are {list(CHECKS)}")

    def __iter__(self) -> Iterator[CheckResult]:
        return iter(self.checks)

    @property
    def failed(self) -> tuple[CheckResult, ...]:
        return tuple(c for c in self.checks if c.status == "failed")

    @property
    def first_failure(self) -> CheckResult | None:
        """The failed check whose first failing sample is earliest (ties: check order)."""
        failed = self.failed
        if not failed:
            return None
        return min(failed, key=lambda c: (c.first_failure_time or 0.0, CHECKS.index(c.name)))

    def summary(self) -> str:
        if self.feasible:
            return "feasible"
        parts = []
        for c in self.failed:
            w = c.worst
            where = f" at {w.joint or w.leg or '-'}, t = {w.time:.4f} s" if w else ""
            parts.append(f"{c.name}{where}: {c.detail}")
        return "infeasible: " + "; ".join(parts)


@dataclass(frozen=True)
class VerifyOptions:
    """``consistency_rtol``: allowed disagreement between q̇ (q̈) and the numerical derivative of
    q (q̇), as a fraction of the velocity (acceleration) limit of the joint."""

    consistency_rtol: float = 0.02
    balance_rtol: float = 1e-6  # planned foot forces: wrench residual over m g (and m g ℓ)


def _names(support: tuple[str, ...]) -> np.ndarray:
    return np.array([[f"{leg}.{j}" for j in JOINT_NAMES] for leg in support])


class _Ctx:
    def __init__(self, traj: Trajectory) -> None:
        self.t = traj.t
        self.support = traj.support
        self.joint_names = _names(traj.support)

    def from_ratio(
        self,
        name: str,
        ratio: np.ndarray,
        value: np.ndarray,
        limit: np.ndarray,
        margin: np.ndarray,
        detail: str,
    ) -> CheckResult:
        """A check from a ``(n, m, 3)`` or ``(n, m)`` or ``(n,)`` ratio array (> 1 fails)."""
        r = np.where(np.isnan(ratio), np.inf, ratio)
        n = len(self.t)
        flat = r.reshape(n, -1)
        fail = (flat > 1.0).any(axis=1)
        k, col = np.unravel_index(int(np.argmax(flat)), flat.shape)
        leg = joint = None
        if r.ndim >= 2:
            li = col // 3 if r.ndim == 3 else col
            leg = self.support[li]
            if r.ndim == 3:
                joint = str(self.joint_names[li, col % 3])

        where = np.unravel_index(int(k) * flat.shape[1] + int(col), r.shape)

        def pick(a: np.ndarray) -> float:
            return float(np.broadcast_to(a, r.shape)[where])  # no copy of the broadcast

        worst = WorstCase(
            time=float(self.t[k]),
            sample=int(k),
            value=pick(value),
            limit=pick(limit),
            margin=pick(margin),
            ratio=float(flat[k, col]),
            leg=leg,
            joint=joint,
        )
        n_failed = int(fail.sum())
        first = float(self.t[np.argmax(fail)]) if n_failed else None
        return CheckResult(
            name, "failed" if n_failed else "passed", worst, n_failed, n, first, detail
        )


def verify(
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    limits: Limits | None = None,
    options: VerifyOptions | None = None,
) -> FeasibilityReport:
    """Check ``traj`` densely against ``limits`` (default: the robot's). Never raises for an
    infeasible trajectory; raises ValueError only when ``traj`` does not match ``stance``."""
    if traj.support != stance.support:
        raise ValueError(
            f"trajectory support {list(traj.support)} differs from stance {list(stance.support)}"
        )
    lim = limits or Limits.from_robot(robot)
    opt = options or VerifyOptions()
    ctx = _Ctx(traj)
    idx = stance.leg_index
    L, eta, hip = robot.link_lengths, robot.eta[idx], robot.hip_body[idx]
    q, qd, qdd, t = traj.q, traj.qd, traj.qdd, traj.t
    R = traj.R
    checks: list[CheckResult] = []

    # reachability of the pose itself, from IK (not from the back-end's q)
    feet_hip = feet_hip_from_pose(traj.position, R, stance.feet_world, hip)
    sol = ik(feet_hip, L, eta, clearance=robot.clearance(idx))
    unreach = (~sol.reachable).astype(float)
    checks.append(_with_reason(
        ctx.from_ratio(
            "reachability", 2.0 * unreach, unreach, np.zeros(1), -unreach,
            "every support foot reachable by IK, links clear of the body (value 1 = not)",
        ), sol.reason, traj.support, t,
    ))  # fmt: skip

    lo, hi = lim.q_min[idx], lim.q_max[idx]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    margin_q = np.minimum(q - lo, hi - q)
    near = np.where(q - lo < hi - q, lo, hi)
    checks.append(
        ctx.from_ratio(
            "joint_position", np.abs(q - mid) / half, q, near, margin_q,
            "q_min ≤ q ≤ q_max per leg and joint, rad",
        )
    )  # fmt: skip

    def rate_check(name: str, value: np.ndarray, limit: np.ndarray, unit: str) -> CheckResult:
        if not np.isfinite(limit).any():
            return CheckResult(name, "skipped", n_samples=len(t), detail="no limit given")
        a = np.abs(value)
        return ctx.from_ratio(name, a / limit, value, limit, limit - a, f"|value| ≤ limit, {unit}")

    checks.append(rate_check("joint_velocity", qd, lim.velocity, "rad/s"))
    checks.append(rate_check("joint_acceleration", qdd, lim.acceleration, "rad/s²"))
    if np.isfinite(lim.jerk).any() and len(t) >= 3:
        jerk = np.gradient(qdd, t, axis=0, edge_order=2)  # 2nd order at the ends too
        checks.append(rate_check("joint_jerk", jerk, lim.jerk, "rad/s³ (numerical, from q̈)"))
    else:
        checks.append(
            CheckResult("joint_jerk", "skipped", n_samples=len(t), detail="no jerk limit given")
        )

    # torques at the back-end's q (NaN q propagates and fails) for the body's dynamic wrench
    trig = leg_trig(q, L)  # one trigonometric pass serves the Jacobian and the FK replay
    J = jacobian_from_trig(trig, L, eta)
    com = traj.position + R @ robot.com
    F, M = body_wrench(robot, R, traj.acceleration, traj.omega, traj.omega_dot)
    model = "min_norm" if traj.foot_forces is None else "foot_forces"
    if traj.foot_forces is None:
        forces = foot_forces_min_norm(stance.feet_world, com, robot.mass, force=F, moment=M)
    else:
        forces = traj.foot_forces
    tau = joint_torques(J, R, forces)
    checks.append(rate_check("joint_torque", tau, lim.torque, f"N·m ({TORQUE_MODELS[model]})"))
    if np.isfinite(lim.omega_no_load).any():
        capacity = lim.tau_stall * (1.0 - np.abs(qd) / lim.omega_no_load)
        a = np.abs(tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(capacity > 0, a / capacity, np.inf)
        checks.append(
            ctx.from_ratio(
                "torque_speed", ratio, tau, capacity, capacity - a,
                "|τ| ≤ τ_stall (1 − |q̇| / ω_no_load), N·m",
            )
        )  # fmt: skip
    else:
        checks.append(
            CheckResult("torque_speed", "skipped", n_samples=len(t), detail="no torque-speed curve")
        )

    w = normalised_manipulability(q, L, trig)  # (n, m)
    floor = lim.manipulability_floor
    checks.append(
        ctx.from_ratio(
            "singularity", _floor_ratio(w, floor), w, np.full(1, floor), w - floor,
            "normalised manipulability (r / Σl) |sin θ3| ≥ floor",
        )
    )  # fmt: skip

    margin = stance.stability_margin(com)
    m_min = lim.min_stability_margin
    checks.append(
        ctx.from_ratio(
            "stability",
            _floor_ratio(margin, m_min),
            margin, np.full(1, m_min), margin - m_min,
            "signed CoM margin in the support polygon ≥ minimum, m",
        )
    )  # fmt: skip

    feet = traj.position[:, None, :] + rotate(R, hip + fk_from_trig(trig, L, eta))
    drift = np.linalg.norm(feet - stance.feet_world, axis=-1)  # (n, m)
    tol = lim.foot_drift_tol
    checks.append(
        ctx.from_ratio(
            "foot_drift", drift / tol, drift, np.full(1, tol), tol - drift,
            "FK replay of q and the pose: planted feet move ≤ tolerance, m",
        )
    )  # fmt: skip

    checks.append(_consistency(ctx, t, q, qd, qdd, lim, opt, traj.breaks))
    checks.extend(_force_checks(ctx, robot, stance, traj.foot_forces, com, F, M, lim, opt))
    feasible = all(c.passed for c in checks)
    return FeasibilityReport(
        feasible, tuple(checks), float(np.nanmin(forces[..., 2])), torque_model=model
    )


def _force_checks(
    ctx: _Ctx,
    robot: Robot,
    stance: Stance,
    forces: np.ndarray | None,
    com: np.ndarray,
    F: np.ndarray,
    M: np.ndarray,
    lim: Limits,
    opt: VerifyOptions,
) -> list[CheckResult]:
    """Planned foot forces ``(n, m, 3)``: do they supply the body's wrench (force and moment
    about the CoM, residual within ``balance_rtol`` of m g, and of m g ℓ with ℓ the feet's
    largest distance from their centroid), and does each stay in its friction cone,
    |f_t| ≤ μ f_z (f_z ≥ 0 follows; an unloaded foot, f = 0, passes)?"""
    n = len(ctx.t)
    if forces is None:
        why = "the plan carries no foot forces (torques from the minimum-norm distribution)"
        return [CheckResult(c, "skipped", n_samples=n, detail=why)
                for c in ("force_balance", "friction_cone")]  # fmt: skip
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
        "force_balance", ratio, value, limit, limit - value,
        "Σ f = m (c̈ + g ẑ) and Σ (P − c) × f = I ω̇ + ω × I ω: residual N (or N·m) within "
        f"{opt.balance_rtol:g} of m g (m g ℓ)",
    )  # fmt: skip
    fz = forces[..., 2]
    ft = np.linalg.norm(forces[..., :2], axis=-1)
    cap = lim.friction * fz
    with np.errstate(divide="ignore", invalid="ignore"):
        cone = np.where(fz > 0, ft / np.where(fz > 0, cap, 1.0), np.where((ft == 0) & (fz == 0),
                        0.0, np.inf))  # fmt: skip
    friction = ctx.from_ratio(
        "friction_cone", cone, ft, cap, cap - ft,
        f"tangential force ≤ μ × normal force (μ = {lim.friction:g}, a foot must push), N",
    )  # fmt: skip
    return [balance, friction]


def _consistency(
    ctx: _Ctx,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    lim: Limits,
    opt: VerifyOptions,
    breaks: np.ndarray | None = None,
) -> CheckResult:
    """q̇ and q̈ against numerical derivatives of q (and q̇), relative to the joint's limits.

    - velocity level, per interval h: the corrected trapezoid rule (Euler–Maclaurin)
      ``Δq/h − (q̇0 + q̇1)/2 + h (q̈1 − q̈0)/12``, O(h⁴) for smooth motion;
    - acceleration level, on uniform grids: ``q̈_k − [2 (q₊ − 2 q + q₋)/h² − (q̇₊ − q̇₋)/(2h)]``,
      O(h⁴) (error −h⁴ q⁽⁶⁾/360); on non-uniform grids the trapezoid rule for q̇ against q̈.

    Piecewise-smooth motion (``breaks``: times where q̈ may step, q̇ having a kink there): on an
    interval holding one break at fraction α of it, both levels use the exact rules for a step
    there — ``Δq̇/h = α q̈₀ + (1 − α) q̈₁`` and ``Δq/h − (q̇₀ + q̇₁)/2 = (q̈₀ − q̈₁) h α (1 − α)/2``,
    each to O(h²) — with the one-sided accelerations taken from the interval's end samples.
    An interval holding two or more breaks is checked as if smooth (it fails when the steps
    matter: sample more densely). Samples whose stencil holds no break are checked as for smooth
    motion, so declaring breaks loosens nothing elsewhere.

    A velocity that does not belong to its positions (a wrong sign, a copy from elsewhere) leaves
    a residual of the order of q̇ itself; a smooth plan leaves a residual of O(h⁴).
    """
    n = len(t)
    if n < 2:
        return CheckResult("consistency", "skipped", n_samples=n, detail="a single sample")
    h = np.diff(t)[:, None, None]
    step, alpha = _break_intervals(t, breaks)  # (n - 1,): one break inside, at fraction α
    a3 = alpha[:, None, None]
    corr = np.where(
        step[:, None, None],
        -(qdd[:-1] - qdd[1:]) * h * a3 * (1.0 - a3) / 2.0,
        h * (qdd[1:] - qdd[:-1]) / 12.0,
    )
    res_v = np.diff(q, axis=0) / h - 0.5 * (qd[1:] + qd[:-1]) + corr
    res_v = np.concatenate([res_v, np.zeros_like(q[:1])])  # interval k reported at sample k
    slope = np.diff(qd, axis=0) / h  # mean q̈ over each interval
    mean_qdd = np.where(step[:, None, None], a3 * qdd[:-1] + (1.0 - a3) * qdd[1:],
                        0.5 * (qdd[1:] + qdd[:-1]))  # fmt: skip
    res_int = slope - mean_qdd  # per interval
    uniform = n >= 3 and np.allclose(np.diff(t), t[1] - t[0], rtol=1e-9, atol=0.0)
    if uniform:
        h0 = t[1] - t[0]
        est = 2.0 * (q[2:] - 2.0 * q[1:-1] + q[:-2]) / h0**2 - (qd[2:] - qd[:-2]) / (2.0 * h0)
        res_a = np.concatenate([np.zeros_like(q[:1]), qdd[1:-1] - est, np.zeros_like(q[:1])])
        if step.any():  # a stencil across a step: the per-interval test of its two intervals
            near = np.zeros(n, dtype=bool)
            near[1:-1] = step[:-1] | step[1:]
            left = np.concatenate([np.zeros_like(q[:1]), res_int])
            right = np.concatenate([res_int, np.zeros_like(q[:1])])
            worse = np.where(np.abs(left) >= np.abs(right), left, right)
            res_a = np.where(near[:, None, None], worse, res_a)
    else:
        res_a = np.concatenate([res_int, np.zeros_like(q[:1])])
    tol_v = opt.consistency_rtol * np.where(np.isfinite(lim.velocity), lim.velocity, 1.0)
    tol_a = opt.consistency_rtol * np.where(np.isfinite(lim.acceleration), lim.acceleration, 1.0)
    rv, ra = np.abs(res_v) / tol_v, np.abs(res_a) / tol_a
    use_v = rv >= ra
    value = np.where(use_v, res_v, res_a)
    limit = np.broadcast_to(np.where(use_v, tol_v, tol_a), value.shape)
    detail = (
        f"q̇, q̈ match O(h⁴) numerical derivatives of q, q̇ within {opt.consistency_rtol:g} of "
        "the limit"
    )
    if step.any():
        detail += f" ({int(step.sum())} intervals hold a declared acceleration step)"
    return ctx.from_ratio(
        "consistency", np.maximum(rv, ra), value, limit, limit - np.abs(value), detail
    )


def _break_intervals(t: np.ndarray, breaks: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Per interval [t_k, t_k+1] (``(n − 1,)`` each): True where it holds exactly one break,
    and the break's fraction α of the interval (a break at a sample is the end of the interval
    before it, α = 1, and the start of the one after, α = 0)."""
    m = max(len(t) - 1, 0)
    step, alpha = np.zeros(m, dtype=bool), np.zeros(m)
    if breaks is None or len(breaks) == 0 or m == 0:
        return step, alpha
    b = np.asarray(breaks, dtype=float)
    b = b[(b > t[0]) & (b < t[-1])]
    k = np.searchsorted(t, b, side="right") - 1  # t[k] ≤ b < t[k + 1]
    count = np.bincount(k, minlength=m)
    at = t[k] == b
    count[k[at] - 1] += 1  # a break at sample k also ends interval k − 1
    one = count == 1
    alpha[k] = (b - t[k]) / (t[k + 1] - t[k])
    alpha[k[at] - 1] = 1.0
    return one, alpha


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
