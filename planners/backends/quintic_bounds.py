"""The quintic's closed-form duration bounds from one dense pass over τ (the module docstring of
:mod:`planners.backends.quintic` derives them): per limit and joint the smallest T over the
samples, each peak refined between grid points, and the joint and instant that hold it.

Two forms (:mod:`planners.engines`): ``"compiled"`` (the default,
:mod:`planners.backends.quintic_kernel`) and ``"numpy"``; tests require the same bounds, joints
and instants from both. Inputs with a NaN or an infinity (a path out of reach) take the numpy
form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import engines
from ..limits import Limits

# the bounds in the order they are reported; the last three only with a finite limit
SERIES = ("velocity", "acceleration", "jerk", "torque", "torque_speed")

Peak = tuple[float, tuple[int, int, int]]  # T bound (s); (sample, leg, joint) that holds it


@dataclass(frozen=True)
class PathSeries:
    """What the bounds read along the path, at ``k`` samples of τ: the path derivatives Q′,
    Q″, Q‴ (``d3`` None without a jerk limit), the torques at rest ``tau0`` and their dynamic
    part at T = 1 ``tau2`` (all ``(k, m, 3)``; N·m for the torques), and the time law's
    derivatives ``s = (s′, s″, s‴)``, each ``(k,)``."""

    d1: np.ndarray
    d2: np.ndarray
    d3: np.ndarray | None
    tau0: np.ndarray
    tau2: np.ndarray
    s: tuple[np.ndarray, np.ndarray, np.ndarray]

    def arrays(self) -> list[np.ndarray]:
        return [self.d1, self.d2, self.tau0, self.tau2] + ([self.d3] if self.d3 is not None else [])


def duration_peaks(p: PathSeries, lim: Limits, engine: str = "compiled") -> dict[str, Peak]:
    """T bounds by limit class (:data:`SERIES` order; ``jerk`` with ``p.d3``, ``torque`` and
    ``torque_speed`` with a finite limit)."""
    on = {
        "velocity": True,
        "acceleration": True,
        "jerk": p.d3 is not None,
        "torque": bool(np.isfinite(lim.torque).any()),
        "torque_speed": bool(np.isfinite(lim.omega_no_load).any()),
    }
    if engines.compiled(engine) and _kernel_applies(p, lim, on):
        return _compiled(p, lim, on)
    s1, s2, s3 = (a[:, None, None] for a in p.s)
    V = p.d1 * s1  # q̇ · T
    series: dict[str, np.ndarray] = {
        "velocity": np.abs(V) / lim.velocity,  # T ≥ this
        "acceleration": np.sqrt(np.abs(p.d2 * s1**2 + p.d1 * s2) / lim.acceleration),
    }
    if p.d3 is not None:
        Jk = p.d3 * s1**3 + 3.0 * p.d2 * s1 * s2 + p.d1 * s3
        series["jerk"] = np.cbrt(np.abs(Jk) / lim.jerk)
    if on["torque"]:
        series["torque"] = _torque_bound(p.tau0, p.tau2, lim.torque, np.zeros_like(V))
    if on["torque_speed"]:
        c = lim.tau_stall * np.abs(V) / lim.omega_no_load
        series["torque_speed"] = _torque_bound(p.tau0, p.tau2, lim.tau_stall, c)
    return {name: _refined_peak(val) for name, val in series.items()}


def _kernel_applies(p: PathSeries, lim: Limits, on: dict[str, bool]) -> bool:
    """Finite inputs, positive limits (velocity and acceleration may be infinite: their bound
    is then 0) and finite ones for the jerk and torque bounds that are on: the cases where
    both forms meet no NaN."""
    if not all(np.isfinite(a).all() for a in p.arrays()):
        return False
    rows = {"velocity": [lim.velocity], "acceleration": [lim.acceleration], "jerk": [lim.jerk]}
    rows |= {"torque": [lim.torque], "torque_speed": [lim.tau_stall, lim.omega_no_load]}
    for name, limit_rows in rows.items():
        for row in limit_rows if on[name] else []:
            finite = name in ("velocity", "acceleration") or np.isfinite(row).all()
            if not (finite and np.all(row > 0)):
                return False
    return True


def _compiled(p: PathSeries, lim: Limits, on: dict[str, bool]) -> dict[str, Peak]:
    from .quintic_kernel import peaks

    rows = np.stack([lim.velocity, lim.acceleration, lim.jerk, lim.torque, lim.tau_stall])
    rows = np.vstack([rows, lim.omega_no_load])
    d3 = p.d1 if p.d3 is None else p.d3  # read only when the jerk bound is on
    args = [p.d1, p.d2, d3, p.tau0, p.tau2, np.stack(p.s), rows]
    d1_, d2_, d3_, t0, t2, s_rows, lim_rows = engines.kernel_arrays(*args)
    flags = np.array([on[name] for name in SERIES], dtype=np.bool_)
    T, at = np.empty(len(SERIES)), np.empty((len(SERIES), 3), dtype=np.int64)
    peaks(d1_, d2_, d3_, t0, t2, s_rows, lim_rows, flags, T, at)
    return {
        name: (float(T[i]), (int(at[i, 0]), int(at[i, 1]), int(at[i, 2])))
        for i, name in enumerate(SERIES)
        if on[name]
    }


def _refined_peak(val: np.ndarray) -> Peak:
    """Maximum over τ of every series ``val (k, ...)``, refined by a parabola through each
    series' sampled peak and its neighbours (error O(h³)); returns (peak, index of the sample
    and series that holds it)."""
    k = np.argmax(val, axis=0)
    km, kp = np.maximum(k - 1, 0), np.minimum(k + 1, len(val) - 1)
    f0 = np.take_along_axis(val, k[None], 0)[0]
    fm = np.take_along_axis(val, km[None], 0)[0]
    fp = np.take_along_axis(val, kp[None], 0)[0]
    curv = 2.0 * f0 - fm - fp
    interior = (k > 0) & (k < len(val) - 1) & (curv > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        peak = np.where(interior, f0 + (fp - fm) ** 2 / (8.0 * curv), f0)
    peak = np.where(np.isfinite(peak), peak, f0)  # a limit ~ 0: the raw peak (inf) stands
    where = np.unravel_index(int(np.argmax(peak)), peak.shape)
    leg, joint = (int(i) for i in where)
    return float(peak[where]), (int(k[where]), leg, joint)


def _first_root(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Smallest w > 0 with a w² + b w + c = 0 for c < 0, b ≥ 0 (inf when the quadratic stays
    negative); the cancellation-free form −2c / (b + √(b² − 4ac))."""
    disc = b * b - 4.0 * a * c
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        w = -2.0 * c / (b + np.sqrt(np.maximum(disc, 0.0)))
    return np.where((disc >= 0) & (b + np.sqrt(np.maximum(disc, 0.0)) > 0), w, np.inf)


def _torque_bound(tau0: np.ndarray, tau2: np.ndarray, cap: np.ndarray, c: np.ndarray) -> np.ndarray:
    """T ≥ this per sample so that |τ0 + τ2 w²| + c w ≤ cap for every w = 1/T below it
    (the quintic module's docstring); ``(k, m, 3)`` arrays, ``cap (3,)``."""
    w = np.minimum(_first_root(tau2, c, tau0 - cap), _first_root(-tau2, c, -tau0 - cap))
    with np.errstate(divide="ignore"):
        return np.where(np.isfinite(w), 1.0 / w, 0.0)


def warm_up() -> None:
    """Load the compiled bounds' pass (from numba's on-disk cache, or compiled into it the first
    time) so that no request pays for it: the quintic back-end's warm-up runs this."""
    k = 3
    ones = np.ones((k, 1, 3))
    s = (np.ones(k), np.ones(k), np.ones(k))
    lim = Limits(
        q_min=-np.ones((6, 3)), q_max=np.ones((6, 3)), velocity=np.ones(3),
        acceleration=np.ones(3), jerk=np.ones(3), torque=np.ones(3), tau_stall=np.ones(3),
        omega_no_load=np.ones(3),
    )  # fmt: skip
    duration_peaks(PathSeries(ones, ones, ones, 0.1 * ones, ones, s), lim)
