"""``hexapose workspace``: the θ–φ slice of the posture workspace Q_N as a PNG."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from .common import RobotOpt, SupportOpt, console, fail, finite, load_robot, numbers, support_legs


def workspace_cmd(
    out: Annotated[Path, typer.Option(help="PNG file to write")] = Path("workspace.png"),
    robot: RobotOpt = "phantomx",
    range_deg: Annotated[float, typer.Option(help="± range of pitch and roll, degrees")] = 25.0,
    n: Annotated[int, typer.Option(help="grid points per axis")] = 101,
    yaw: Annotated[float, typer.Option(help="yaw of the slice, degrees")] = 0.0,
    lift: Annotated[float, typer.Option(help="body height change, metres")] = 0.0,
    goal: Annotated[str | None, typer.Option(help="pitch,roll in degrees to mark")] = None,
    support: SupportOpt = None,
) -> None:
    """Map the θ–φ slice of the posture workspace and write it as a PNG."""
    import numpy as np

    from planners import Stance
    from planners.plot import workspace_slice_png
    from planners.workspace import GridSpec, map_workspace

    finite("--range-deg", range_deg, positive=True)
    finite("--yaw", yaw)
    finite("--lift", lift)
    if not 2 <= n <= 1001:
        fail(f"--n must be between 2 and 1001, got {n}")
    marks = None if goal is None else tuple(math.radians(v) for v in numbers("--goal", goal, 2))
    r = load_robot(robot)
    try:
        stance = Stance.default(r, support_legs(support))
    except ValueError as e:
        fail(f"--support: {e}")
    a = np.radians(np.linspace(-range_deg, range_deg, n))
    ws = map_workspace(r, stance, GridSpec(np.radians([yaw]), a, a, dz=np.array([lift])))
    height = r.standing.body_height + lift
    title = (
        f"{r.name}, stance {','.join(stance.support)}, body height {height * 1e3:.0f} mm, "
        f"ψ = {yaw:g}°: {ws.feasible_fraction:.0%} feasible"
    )
    out.write_bytes(workspace_slice_png(ws, title=title, goal=marks))  # type: ignore[arg-type]
    console.print(f"{ws.feasible_fraction:.1%} feasible; wrote {out}")
    counts = ws.failure_counts()
    if counts:
        table = Table("constraint", "cells failing")
        for k, v in sorted(counts.items(), key=lambda kv: -kv[1])[:12]:
            table.add_row(k, str(v))
        console.print(table)
