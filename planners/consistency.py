"""The verifier's consistency check: q̇ and q̈ must belong to q (docs/verifier.md).

A velocity that does not belong to its positions (a wrong sign, a copy from elsewhere) leaves a
residual of the order of q̇ itself; a smooth plan leaves one of O(h⁴). Piecewise-smooth motion
declares its acceleration steps (``breaks``) and is checked with the exact rules for a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .limits import Limits
from .report import Check, CheckResult, ReportBuilder


@dataclass(frozen=True)
class VerifyOptions:
    """``consistency_rtol``: allowed disagreement between q̇ (q̈) and the numerical derivative of
    q (q̇), as a fraction of the velocity (acceleration) limit of the joint."""

    consistency_rtol: float = 0.02
    balance_rtol: float = 1e-6  # planned foot forces: wrench residual over m g (and m g ℓ)


def consistency(
    ctx: ReportBuilder,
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
        return CheckResult(Check.CONSISTENCY, "skipped", n_samples=n, detail="a single sample")
    tol_v, tol_a = _tolerances(lim, opt)
    detail = DETAIL.format(opt.consistency_rtol)
    if ctx.compiled and _smooth_uniform(t, breaks) and q.ndim == 3:
        return ctx.from_ratio(Check.CONSISTENCY, *_compiled(t, q, qd, qdd, tol_v, tol_a), detail)
    dt = np.diff(t)
    h = dt[:, None, None]
    step, alpha = _break_intervals(t, breaks)  # (n - 1,): one break inside, at fraction α
    stepped = bool(step.any())
    dqdd = qdd[1:] - qdd[:-1]
    if stepped:
        a3, s3 = alpha[:, None, None], step[:, None, None]
        corr = np.where(s3, dqdd * h * a3 * (1.0 - a3) / 2.0, h * dqdd / 12.0)
        mean_qdd = np.where(s3, a3 * qdd[:-1] + (1.0 - a3) * qdd[1:], 0.5 * (qdd[1:] + qdd[:-1]))
    else:  # smooth throughout: the rules for a step are not needed
        corr, mean_qdd = h * dqdd / 12.0, None
    res_v = np.empty_like(q)
    res_v[:-1] = (q[1:] - q[:-1]) / h - 0.5 * (qd[1:] + qd[:-1]) + corr
    res_v[-1] = 0.0  # interval k reported at sample k
    h0 = t[1] - t[0]
    uniform = n >= 3 and bool(np.all(np.abs(dt - h0) <= 1e-9 * abs(h0)))
    res_int = None  # per interval: the mean q̈ from q̇ against the rule's mean of q̈
    if stepped or not uniform:
        res_int = (qd[1:] - qd[:-1]) / h - (
            mean_qdd if mean_qdd is not None else 0.5 * (qdd[1:] + qdd[:-1])
        )
    res_a = np.zeros_like(q)
    if uniform:
        est = 2.0 * (q[2:] - 2.0 * q[1:-1] + q[:-2]) / h0**2 - (qd[2:] - qd[:-2]) / (2.0 * h0)
        res_a[1:-1] = qdd[1:-1] - est
        if res_int is not None:  # a stencil across a step: the test of its two intervals
            near = np.zeros(n, dtype=bool)
            near[1:-1] = step[:-1] | step[1:]
            left = np.concatenate([np.zeros_like(q[:1]), res_int])
            right = np.concatenate([res_int, np.zeros_like(q[:1])])
            worse = np.where(np.abs(left) >= np.abs(right), left, right)
            res_a = np.where(near[:, None, None], worse, res_a)
    elif res_int is not None:
        res_a[:-1] = res_int
    rv, ra = np.abs(res_v) / tol_v, np.abs(res_a) / tol_a
    use_v = rv >= ra
    value = np.where(use_v, res_v, res_a)
    limit = np.broadcast_to(np.where(use_v, tol_v, tol_a), value.shape)
    if stepped:
        detail += f" ({int(step.sum())} intervals hold a declared acceleration step)"
    return ctx.from_ratio(
        Check.CONSISTENCY, np.maximum(rv, ra), value, limit, limit - np.abs(value), detail
    )


DETAIL = "q̇, q̈ match O(h⁴) numerical derivatives of q, q̇ within {:g} of the limit"


def _tolerances(lim: Limits, opt: VerifyOptions) -> tuple[np.ndarray, np.ndarray]:
    """The residuals' tolerances ``(3,)`` at the velocity and the acceleration level: the
    option's share of the joint's limit (of 1 where the limit is not finite)."""
    v, a = lim.velocity, lim.acceleration
    rtol = opt.consistency_rtol
    return rtol * np.where(np.isfinite(v), v, 1.0), rtol * np.where(np.isfinite(a), a, 1.0)


def _smooth_uniform(t: np.ndarray, breaks: np.ndarray | None) -> bool:
    """No declared step inside the samples and a uniform grid of at least three: the case the
    compiled pass takes (the others are rare and stay in numpy)."""
    if len(t) < 3 or (breaks is not None and np.any((breaks > t[0]) & (breaks < t[-1]))):
        return False
    h0 = t[1] - t[0]
    return bool(np.all(np.abs(np.diff(t) - h0) <= 1e-9 * abs(h0)))


def _compiled(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    tol_v: np.ndarray,
    tol_a: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The smooth, uniform case in one compiled pass: (ratio, value, limit, margin), each
    ``(n, m, 3)``, as the numpy form computes them."""
    from .engines import kernel_arrays
    from .verify_kernel import smooth_consistency

    t, q, qd, qdd, tol_v, tol_a = kernel_arrays(t, q, qd, qdd, tol_v, tol_a)
    out = np.empty((4, *q.shape))
    h0 = t[1] - t[0]  # as the numpy form has it, its square too
    smooth_consistency(t, q, qd, qdd, tol_v, tol_a, float(h0), float(h0**2), out)
    return out[0], out[1], out[2], out[3]


AT_SAMPLE = 1e-9  # a break this close to a sample, relative to the interval, is at it


def _break_intervals(t: np.ndarray, breaks: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Per interval [t_k, t_k+1] (``(n − 1,)`` each): True where it holds exactly one break,
    and the break's fraction α of the interval (a break at a sample is the end of the interval
    before it, α = 1, and the start of the one after, α = 0). A break within
    :data:`AT_SAMPLE` of an interval from a sample is at that sample: T k / N and a grid's
    own sample there differ by rounding, and the sample's q̈ may come from either side."""
    m = max(len(t) - 1, 0)
    step, alpha = np.zeros(m, dtype=bool), np.zeros(m)
    if breaks is None or len(breaks) == 0 or m == 0:
        return step, alpha
    b = np.asarray(breaks, dtype=float)
    b = b[(b > t[0]) & (b < t[-1])]
    k = np.searchsorted(t, b, side="right") - 1  # t[k] ≤ b < t[k + 1]
    h = t[k + 1] - t[k]
    up = (t[k + 1] - b <= AT_SAMPLE * h) & (k + 1 < m)  # at the next sample (not the last)
    down = (b - t[k] <= AT_SAMPLE * h) & (k > 0)  # at its own (not the first)
    b = np.where(up, t[k + 1], np.where(down, t[k], b))
    k = np.where(up, k + 1, k)
    count = np.bincount(k, minlength=m)
    at = t[k] == b
    count[k[at] - 1] += 1  # a break at sample k also ends interval k − 1
    one = count == 1
    alpha[k] = (b - t[k]) / (t[k + 1] - t[k])
    alpha[k[at] - 1] = 1.0
    return one, alpha
