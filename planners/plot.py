"""Figures (matplotlib, imported only when a figure is drawn). Degrees on axes."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from .limits import Limits
from .robot import JOINT_NAMES, LEG_NAMES
from .trajectory import Trajectory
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
) -> bytes:
    """PNG of the θ–φ plane of ``ws`` at one yaw (default: the middle one), each cell shaded by
    its binding constraint (first failing kind: reach, coxa, femur, tibia, singularity,
    stability)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    plt = _pyplot()
    _, _, _, yaw, pitch, roll = ws.grid.axes
    k = len(yaw) // 2 if yaw_index is None else yaw_index
    if not 0 <= k < len(yaw):
        raise ValueError(f"yaw_index {k} outside 0..{len(yaw) - 1}")
    cat = ws.binding()[translation_index][k]  # (n_pitch, n_roll)
    cmap = ListedColormap([_COLOURS[c] for c in CATEGORIES])
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=100)

    def span(a: np.ndarray) -> tuple[float, float]:  # a single value still gets a visible cell
        lo, hi = float(np.degrees(a[0])), float(np.degrees(a[-1]))
        return (lo - 0.5, hi + 0.5) if hi == lo else (lo, hi)

    extent = (*span(roll), *span(pitch))
    ax.imshow(
        cat, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=len(CATEGORIES) - 0.5,
        aspect="auto", interpolation="nearest",
    )  # fmt: skip
    ax.set_xlabel("roll φ (about X), deg")
    ax.set_ylabel("pitch θ (about Y, sideways), deg")
    frac = float((cat == 0).mean())
    ax.set_title(
        title or f"posture workspace at ψ = {np.degrees(yaw[k]):.1f}° ({frac:.0%} feasible)"
    )
    present = sorted(set(np.unique(cat).tolist()))
    ax.legend(
        handles=[Patch(color=_COLOURS[CATEGORIES[i]], label=CATEGORIES[i]) for i in present],
        loc="upper right", fontsize=8, framealpha=0.8,
    )  # fmt: skip
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def plan_png(traj: Trajectory, limits: Limits, *, title: str | None = None) -> bytes:
    """PNG of joint angles and velocities against their limits, one column per joint type."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), dpi=100, sharex=True)
    idx = [LEG_NAMES.index(leg) for leg in traj.support]
    for j, joint in enumerate(JOINT_NAMES):
        ax_q, ax_v = axes[0, j], axes[1, j]
        for k, leg in enumerate(traj.support):
            (line,) = ax_q.plot(traj.t, np.degrees(traj.q[:, k, j]), label=leg)
            ax_v.plot(traj.t, np.degrees(traj.qd[:, k, j]), color=line.get_color())
            for bound in (limits.q_min[idx[k], j], limits.q_max[idx[k], j]):
                ax_q.axhline(np.degrees(bound), color=line.get_color(), ls=":", lw=0.8)
        if np.isfinite(limits.velocity[j]):
            for sign in (-1, 1):
                ax_v.axhline(sign * np.degrees(limits.velocity[j]), color="k", ls="--", lw=1)
        ax_q.set_title(joint)
        ax_q.set_ylabel("angle, deg")
        ax_v.set_ylabel("velocity, deg/s")
        ax_v.set_xlabel("t, s")
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle(title or "joint angles and velocities (dotted/dashed: limits)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
