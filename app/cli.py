"""The ``hexapose`` command line: serve, plan, workspace, robots. Degrees at this edge only."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from planners import Robot

cli = typer.Typer(help="hexapose: steady posture transitions for hexapods", no_args_is_help=True)
console = Console()


@cli.command()
def serve(
    host: Annotated[str, typer.Option(help="interface to bind")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="TCP port")] = 8000,
    workers: Annotated[int, typer.Option(help="worker processes")] = 1,
    log_level: Annotated[str, typer.Option(help="uvicorn log level")] = "info",
) -> None:
    """Start the HTTP service (default robot phantomx; no configuration needed)."""
    import uvicorn

    uvicorn.run("app.main:app", host=host, port=port, workers=workers, log_level=log_level)


@cli.command("plan")
def plan_cmd(
    yaw: Annotated[float, typer.Option(help="goal yaw ψ, degrees")] = 0.0,
    pitch: Annotated[float, typer.Option(help="goal pitch θ (about Y, sideways), degrees")] = 0.0,
    roll: Annotated[float, typer.Option(help="goal roll φ (about X), degrees")] = 0.0,
    lift: Annotated[float, typer.Option(help="body translation up, metres")] = 0.0,
    robot: Annotated[str, typer.Option(help="preset name or a YAML/JSON file")] = "phantomx",
    backend: Annotated[str, typer.Option(help="planning back-end")] = "quintic",
    path: Annotated[str, typer.Option(help="euler or geodesic")] = "euler",
    duration: Annotated[float | None, typer.Option(help="fixed T, seconds")] = None,
    dt: Annotated[float, typer.Option(help="output sample period, seconds")] = 0.01,
    support: Annotated[str | None, typer.Option(help="support legs, e.g. RF,RR,LM")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the API's JSON response")] = False,
    plot: Annotated[Path | None, typer.Option(help="write a PNG of joints vs limits")] = None,
) -> None:
    """Plan a posture transition from the standing pose and print the feasibility report."""
    from hexapose_client import models as m

    from planners.planning import plan

    from .convert import RequestError, build_problem, plan_response
    from .settings import Settings

    req = m.PlanRequest(
        robot=_robot_ref(robot),
        stance=m.StanceSpec(support=support.split(",") if support else None),  # type: ignore[arg-type]
        goal=m.Pose(
            euler=[math.radians(yaw), math.radians(pitch), math.radians(roll)], position=None
        ),
        backend=backend,
        options=m.PlanOptions(path=path, duration=duration, dt=dt),  # type: ignore[arg-type]
        output="columns" if as_json else "none",
    )
    try:
        problem = build_problem(req, Settings())
        if lift:
            from dataclasses import replace

            goal = replace(problem.goal, position=problem.goal.position + [0.0, 0.0, lift])
            problem = replace(problem, goal=goal)
        res = plan(problem, backend)
    except (RequestError, ValueError, KeyError) as e:
        errors = getattr(e, "errors", None)
        console.print(f"[red]error:[/red] {errors or e}")
        raise typer.Exit(2) from None
    if as_json:
        typer.echo(
            plan_response(res, "columns", problem).model_dump_json(indent=2, exclude_none=True)
        )
    else:
        _print_report(res)
    if plot is not None and res.trajectory is not None:
        from planners.plot import plan_png

        plot.write_bytes(plan_png(res.trajectory, problem.limits))
        console.print(f"wrote {plot}")
    raise typer.Exit(0 if res.ok else 1)


def _print_report(res: object) -> None:
    from planners.planning import PlanResult

    assert isinstance(res, PlanResult)
    colour = "green" if res.ok else "red"
    console.print(f"[bold]{res.backend}[/bold]: [{colour}]{res.status.value}[/{colour}] "
                  f"{res.message}")  # fmt: skip
    T = res.details.get("T")
    if T is not None:
        binding = res.details.get("bounds", {}).get("binding", {})
        console.print(
            f"T = {T:.4f} s; binding: {binding.get('limit')} {binding.get('joint') or ''}"
        )
    if res.report is None:
        return
    table = Table("check", "status", "worst at", "t (s)", "value", "limit", "ratio", "failed")
    for c in res.report.checks:
        w = c.worst
        st = {"passed": "[green]passed[/green]", "failed": "[red]failed[/red]"}.get(
            c.status, c.status
        )
        if w is None:
            table.add_row(c.name, st, "", "", "", "", "", "")
            continue
        cells = (w.joint or w.leg or "", f"{w.time:.3f}", f"{w.value:.4g}", f"{w.limit:.4g}")
        table.add_row(c.name, st, *cells, f"{w.ratio:.3f}", f"{c.n_failed}/{c.n_samples}")
    console.print(table)


@cli.command()
def workspace(
    out: Annotated[Path, typer.Option(help="PNG file to write")] = Path("workspace.png"),
    robot: Annotated[str, typer.Option(help="preset name or a YAML/JSON file")] = "phantomx",
    range_deg: Annotated[float, typer.Option(help="± range of pitch and roll, degrees")] = 25.0,
    n: Annotated[int, typer.Option(help="grid points per axis")] = 101,
    yaw: Annotated[float, typer.Option(help="yaw of the slice, degrees")] = 0.0,
    support: Annotated[str | None, typer.Option(help="support legs, e.g. RF,RR,LM")] = None,
) -> None:
    """Map the θ–φ slice of the posture workspace and write it as a PNG."""
    import numpy as np

    from planners import Stance
    from planners.plot import workspace_slice_png
    from planners.workspace import GridSpec, map_workspace

    r = _load_robot(robot)
    stance = Stance.default(r, support.split(",") if support else None)
    a = np.radians(np.linspace(-range_deg, range_deg, n))
    ws = map_workspace(r, stance, GridSpec(np.radians([yaw]), a, a))
    out.write_bytes(workspace_slice_png(ws))
    console.print(f"{ws.feasible_fraction:.1%} feasible; wrote {out}")
    counts = ws.failure_counts()
    if counts:
        table = Table("constraint", "cells failing")
        for k, v in sorted(counts.items(), key=lambda kv: -kv[1])[:12]:
            table.add_row(k, str(v))
        console.print(table)


@cli.command()
def robots() -> None:
    """List the robot presets."""
    from planners import PRESETS, get_preset

    table = Table("name", "description", "mass (kg)", "links l1/l2/l3 (mm)")
    for name in sorted(PRESETS):
        r = get_preset(name)
        table.add_row(name, r.description, f"{r.mass:.3g}",
                      "/".join(f"{v * 1000:.1f}" for v in r.link_lengths))  # fmt: skip
    console.print(table)


def _robot_ref(ref: str) -> str | dict[str, object]:
    p = Path(ref)
    if p.suffix.lower() in (".yaml", ".yml", ".json") and p.exists():
        data: dict[str, object] = json.loads(_load_robot(ref).model_dump_json())
        return data
    return ref


def _load_robot(ref: str) -> Robot:
    from planners import get_preset

    p = Path(ref)
    if p.suffix.lower() in (".yaml", ".yml", ".json") and p.exists():
        return Robot.load(p)
    try:
        return get_preset(ref)
    except KeyError as e:
        console.print(f"[red]error:[/red] {e.args[0]}")
        raise typer.Exit(2) from None


def main() -> None:
    cli()


if __name__ == "__main__":
    main()
