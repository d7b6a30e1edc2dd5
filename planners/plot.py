"""Figures (matplotlib, imported only when a figure is drawn). Degrees on axes."""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FieldError
from .limits import Limits
from .robot import JOINT_NAMES, LEG_NAMES
from .workspace import CATEGORIES, WorkspaceMap

_COLOURS = {
    "feasible": "#2ca02c",
    "reach": "#7f7f7f",
    "clearance": "#8c564b",
    "coxa": "#1f77b4",
    "femur": "#ff7f0e",
    "tibia": "#9467bd",
    "singularity": "#d62728",
    "stability": "#000000",
    "unevaluated": "#ffffff",
}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def workspace_slice_png(
    ws: WorkspaceMap,
    *,
    yaw_index: int | None = None,
    translation_index: tuple[int, int, int] = (0, 0, 0),
    title: str | None = None,
    goal: tuple[float, float] | None = None,
) -> bytes:
    """PNG of the θ–φ plane of ``ws`` at one yaw (default: the middle one): each cell shaded by
    its binding constraint (first failing kind: reach, clearance, coxa, femur, tibia,
    singularity, stability), the boundary of the feasible set drawn as a contour, the nominal
    (level) pose marked with a cross and ``goal = (pitch, roll)`` (rad) with a star."""
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    plt = _pyplot()
    _, _, _, yaw, pitch, roll = ws.grid.axes
    k = len(yaw) // 2 if yaw_index is None else yaw_index
    if not 0 <= k < len(yaw):
        raise FieldError(("png_yaw_index",), f"{k} is outside 0..{len(yaw) - 1}")
    cat = ws.binding()[translation_index][k]  # (n_pitch, n_roll)
    cmap = ListedColormap([_COLOURS[c] for c in CATEGORIES])
    fig, ax = plt.subplots(figsize=(6.8, 5.4), dpi=100)

    def span(a: np.ndarray) -> tuple[float, float]:  # a single value still gets a visible cell
        lo, hi = float(np.degrees(a[0])), float(np.degrees(a[-1]))
        return (lo - 0.5, hi + 0.5) if hi == lo else (lo, hi)

    extent = (*span(roll), *span(pitch))
    ax.imshow(
        cat,
        origin="lower",
        extent=extent,
        cmap=cmap,
        vmin=-0.5,
        vmax=len(CATEGORIES) - 0.5,
        aspect="auto",
        interpolation="nearest",
        alpha=0.85,
    )
    handles: list[Any] = []
    feasible = (cat == 0).astype(float)
    if len(pitch) > 1 and len(roll) > 1 and 0 < feasible.mean() < 1:
        ax.contour(
            np.degrees(roll), np.degrees(pitch), feasible, levels=[0.5], colors="k", linewidths=1.6
        )
        handles.append(Line2D([], [], color="k", lw=1.6, label="boundary of Q_N"))
    ax.plot(0.0, 0.0, "x", color="white", mew=2.5, ms=11)
    ax.plot(0.0, 0.0, "x", color="k", mew=1.2, ms=10)
    handles.append(Line2D([], [], marker="x", color="k", ls="", label="level (nominal) pose"))
    if goal is not None:
        ax.plot(np.degrees(goal[1]), np.degrees(goal[0]), "*", color="yellow", mec="k", ms=16)
        handles.append(
            Line2D([], [], marker="*", color="yellow", mec="k", ls="", ms=12, label="goal")
        )
    ax.set_xlabel("roll φ (about X, nose up/down), deg")
    ax.set_ylabel("pitch θ (about Y, sideways), deg")
    frac = float((cat == 0).mean())
    ax.set_title(
        title or f"posture workspace at ψ = {np.degrees(yaw[k]):.1f}° ({frac:.0%} feasible)",
        fontsize=10,
    )
    present = sorted(set(np.unique(cat).tolist()))
    handles += [Patch(color=_COLOURS[CATEGORIES[i]], label=CATEGORIES[i]) for i in present]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return _png(fig)


@dataclass(frozen=True)
class PlanFigure:
    """What a plan figure shows. Arrays ``(n, m, 3)`` over samples, support legs and joints
    (rad, rad/s, rad/s², N·m); ``t (n,)`` s. ``mark`` = (time, label) of the binding instant."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    support: tuple[str, ...]
    limits: Limits
    title: str
    mark: tuple[float, str] | None = None
    phase: dict[str, Any] | None = None  # toppra's phase plane: sigma, sd, sd_max, sd_controllable


def plan_png(fig_data: PlanFigure) -> bytes:
    """PNG of a plan: rows position, velocity, acceleration, torque; one column per joint type
    (every support leg a line), each against its limit (dashed); samples over a limit in red;
    the binding instant as a vertical line."""
    plt = _pyplot()
    d = fig_data
    lim = d.limits
    idx = [LEG_NAMES.index(leg) for leg in d.support]
    rows = (
        ("angle, deg", np.degrees(d.q), None),
        ("velocity, deg/s", np.degrees(d.qd), np.degrees(lim.velocity)),
        ("acceleration, deg/s²", np.degrees(d.qdd), np.degrees(lim.acceleration)),
        ("torque, N·m", d.tau, lim.torque),
    )
    n_rows = 5 if d.phase else 4
    fig = plt.figure(figsize=(13, 2.5 * n_rows), dpi=90)
    gs = fig.add_gridspec(n_rows, 3)
    axes = np.empty((4, 3), dtype=object)
    for r in range(4):
        for j in range(3):
            axes[r, j] = fig.add_subplot(gs[r, j], sharex=axes[0, 0] if r or j else None)
    lo_q, hi_q = np.degrees(lim.q_min[idx]), np.degrees(lim.q_max[idx])  # (m, 3)
    for r, (label, val, bound) in enumerate(rows):
        for j, joint in enumerate(JOINT_NAMES):
            ax = axes[r, j]
            for k, leg in enumerate(d.support):
                ax.plot(d.t, val[:, k, j], lw=1.0, label=leg)
            if bound is None:  # position limits are per leg: dotted in the leg's colour
                over = (val[..., j] > hi_q[:, j]) | (val[..., j] < lo_q[:, j])
                for k, line in enumerate(ax.get_lines()[: len(d.support)]):
                    for bq in {float(lo_q[k, j]), float(hi_q[k, j])}:
                        ax.axhline(bq, color=line.get_color(), ls=":", lw=0.9)
            else:
                over = np.abs(val[..., j]) > bound[j]
                if np.isfinite(bound[j]):
                    for sign in (-1, 1):
                        ax.axhline(sign * bound[j], color="k", ls="--", lw=0.9)
            kk, ll = np.nonzero(over)
            if len(kk):
                ax.plot(d.t[kk], val[kk, ll, j], "o", color="red", ms=3, label="over the limit")
            if d.mark is not None:
                ax.axvline(d.mark[0], color="tab:red", ls="-.", lw=1.2)
            if r == 0:
                ax.set_title(joint)
            if j == 0:
                ax.set_ylabel(label)
            if r == 3:
                ax.set_xlabel("t, s")
    axes[0, 0].legend(fontsize=7, ncol=3, loc="best")
    if d.phase:
        _phase_axes(fig.add_subplot(gs[4, :]), d.phase)
    sub = (
        "dashed: rate and torque limits; dotted: each leg's position limits; red dots: over a limit"
    )
    if d.mark is not None:
        sub += f"\ndash-dotted line: {d.mark[1]}"
    fig.suptitle(f"{d.title}\n{sub}", fontsize=11)
    fig.tight_layout()
    return _png(fig)


def _phase_axes(ax: Any, phase: dict[str, Any]) -> None:
    """ṡ against σ with the limit curves (toppra's phase plane)."""
    sigma = np.asarray(phase["sigma"], dtype=float)

    def arr(key: str) -> np.ndarray:
        return np.array([np.nan if v is None else v for v in phase.get(key) or []], dtype=float)

    sd = arr("sd")
    for key, style, label in (
        ("sd_max", "k--", "maximum velocity curve (velocity, torque-speed limits)"),
        ("sd_controllable", "k:", "controllable bound (acceleration limits, stop at the end)"),
    ):
        curve = arr(key)
        if len(curve) == len(sigma):
            ax.plot(sigma, curve, style, lw=1.1, label=label)
    ax.plot(sigma, sd, lw=1.8, color="tab:blue", label="chosen ṡ(σ)")
    top = float(np.nanmax(sd)) if len(sd) else 1.0
    ax.set_ylim(0.0, 1.6 * top if top > 0 else 1.0)
    ax.set_xlabel("path parameter σ")
    ax.set_ylabel("ṡ, 1/s")
    ax.set_title("phase plane", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")


def _png(fig: Any) -> bytes:
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def simulation_png(
    t: np.ndarray,
    euler: np.ndarray,
    planned_euler: np.ndarray,
    torque: np.ndarray,
    predicted_torque: np.ndarray,
    joint_names: list[str],
    title: str = "",
) -> bytes:
    """Planned vs simulated body angles ``(n, 3)`` rad and the simulated against the predicted
    joint torques ``(n, k)`` N·m (the four joints with the largest simulated peaks drawn) over
    plan time ``t (n,)`` s."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for j, (name, color) in enumerate(zip(("ψ", "θ", "φ"), ("C0", "C1", "C2"), strict=True)):
        ax1.plot(t, np.degrees(planned_euler[:, j]), color=color, lw=1, ls="--")
        ax1.plot(t, np.degrees(euler[:, j]), color=color, lw=1.6, label=f"{name} simulated")
    ax1.set_ylabel("body angle, ° (dashed: planned)")
    ax1.legend(fontsize=8, loc="best")
    peaks = np.argsort(-np.abs(torque).max(axis=0))[:4]
    for c, k in enumerate(peaks):
        ax2.plot(t, predicted_torque[:, k], color=f"C{c}", lw=1, ls="--")
        ax2.plot(t, torque[:, k], color=f"C{c}", lw=1.2, label=joint_names[k])
    ax2.set_ylabel("torque, N·m (dashed: predicted)")
    ax2.set_xlabel("plan time, s (negative: settling)")
    ax2.legend(fontsize=8, loc="best")
    for ax in (ax1, ax2):
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.grid(alpha=0.3)
    if title:
        ax1.set_title(title, fontsize=10)
    return _png(fig)
