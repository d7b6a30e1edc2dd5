"""``hexapose workspace``: the θ–φ slice of the posture workspace Q_N as a PNG; ``hexapose
ranges``: each body axis's feasible interval around a pose."""

from __future__ import annotations

import base64
import math
from pathlib import Path
from typing import Annotated

import typer
from hexapose_client import models as m
from rich.table import Table

from .common import (
    BudgetOpt,
    RobotOpt,
    SupportOpt,
    UrlOpt,
    call_remote,
    console,
    fail,
    finite,
    first_error,
    load_robot,
    local,
    numbers,
    remote,
    robot_ref,
    support_legs,
    through,
    write_file,
)


def workspace_cmd(
    out: Annotated[Path, typer.Option(help="PNG file to write")] = Path("workspace.png"),
    robot: RobotOpt = "phantomx",
    range_deg: Annotated[float, typer.Option(help="± range of pitch and roll, degrees")] = 25.0,
    n: Annotated[int, typer.Option(help="grid points per axis")] = 101,
    yaw: Annotated[float, typer.Option(help="yaw of the slice, degrees")] = 0.0,
    lift: Annotated[float, typer.Option(help="body height change, metres")] = 0.0,
    goal: Annotated[str | None, typer.Option(help="pitch,roll in degrees to mark")] = None,
    support: SupportOpt = None,
    budget: BudgetOpt = None,
    url: UrlOpt = None,
) -> None:
    """Map the θ–φ slice of the posture workspace, write it as a PNG and print how many cells
    fail each check of each leg (every failure class the API reports)."""
    finite("--range-deg", range_deg, positive=True)
    finite("--yaw", yaw)
    finite("--lift", lift)
    finite("--budget", budget, positive=True)
    if not 2 <= n <= 1001:
        fail(f"--n: must be between 2 and 1001 (got {n})")
    marks = None if goal is None else tuple(math.radians(v) for v in numbers("--goal", goal, 2))
    r = load_robot(robot)
    a = math.radians(range_deg)
    try:
        req = m.WorkspaceRequest(
            robot=robot_ref(robot),
            stance=m.StanceSpec(support=support_legs(support)),  # type: ignore[arg-type]
            grid=m.GridSpec(
                yaw=m.Axis(min=math.radians(yaw), max=math.radians(yaw), num=1),
                pitch=m.Axis(min=-a, max=a, num=n),
                roll=m.Axis(min=-a, max=a, num=n),
                dz=m.TranslationAxis(min=lift, max=lift, num=1),
            ),
            budget_s=budget,
            png=url is not None,
        )
    except ValueError as e:
        fail(f"--support: {e}")
    if url:  # the service draws the slice
        with remote(url) as c:
            resp = call_remote(c.workspace, req)
        if resp.png_base64 is not None:
            write_file("--out", out, base64.b64decode(resp.png_base64))
    else:
        from .. import service
        from ..settings import Settings

        resp = local(service.workspace, req, Settings(compute="thread"))
        _draw_locally(req, r, out, marks)
    status = "" if resp.status == "ok" else f" ({resp.status}: a partial map)"
    console.print(f"{resp.feasible_fraction:.1%} feasible{status}; wrote {out}")
    counts = resp.failure_counts
    if counts:
        table = Table("constraint", "cells failing", title=f"{len(counts)} failure classes")
        for k, v in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
            table.add_row(k, str(v))
        console.print(table)


def _draw_locally(req: m.WorkspaceRequest, r: object, out: Path, marks: object) -> None:
    """The same slice drawn here, with its title and the goal marked."""
    from planners.plot import workspace_slice_png
    from planners.workspace import map_workspace

    from ..convert import build_stance, resolve_robot
    from ..service.workspace import grid_spec
    from ..settings import Settings

    robot = resolve_robot(req.robot)
    stance = build_stance(robot, req.stance)
    ws = map_workspace(robot, stance, grid_spec(req, Settings()))
    lift = req.grid.dz.min
    height = robot.standing.body_height + lift
    yaw = math.degrees(req.grid.yaw.min)
    title = (
        f"{robot.name}, stance {','.join(stance.support)}, body height {height * 1e3:.0f} mm, "
        f"ψ = {yaw:g}°: {ws.feasible_fraction:.0%} feasible"
    )
    write_file("--out", out, workspace_slice_png(ws, title=title, goal=marks))  # type: ignore[arg-type]


def ranges_cmd(
    euler: Annotated[str, typer.Option(help="ψ,θ,φ of the pose in degrees")] = "0,0,0",
    position: Annotated[
        str | None, typer.Option(help="x,y,z of the body in metres (default: standing)")
    ] = None,
    robot: RobotOpt = "phantomx",
    support: SupportOpt = None,
    url: UrlOpt = None,
) -> None:
    """Each body axis's feasible interval around a pose with the other five held (angles in
    degrees, shifts in mm), and the check, leg and joint that bind past each end. Exit 1 if the
    pose itself is infeasible."""
    e = [math.radians(v) for v in numbers("--euler", euler, 3)]
    pos = None if position is None else numbers("--position", position, 3)
    try:
        req = m.RangesRequest(
            robot=robot_ref(robot),
            stance=m.StanceSpec(support=support_legs(support)),  # type: ignore[arg-type]
            pose=m.Pose(position=pos, euler=e),
        )
    except ValueError as err:
        fail(first_error(err))
    resp: m.RangesResponse = through("ranges", req, url)
    if resp.ranges is None:
        console.print(f"[red]the pose is infeasible[/red]: {', '.join(resp.failures)}")
        raise typer.Exit(1)
    table = Table("axis", "min", "at", "max", "bound below by", "bound above by")
    for axis, r in resp.ranges.items():
        scale, unit = (math.degrees(1.0), "°") if r.unit == "rad" else (1e3, " mm")
        ends = [f"{v * scale:.3f}{unit}" for v in (r.min, r.value, r.max)]
        table.add_row(axis, *ends, _bound(r.min_binding), _bound(r.max_binding))
    console.print(table)


def _bound(b: m.Binding | None) -> str:
    if b is None:
        return "search span"
    return f"{b.check} ({b.joint or b.leg})" if b.leg else b.check
