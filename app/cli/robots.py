"""``hexapose robots`` (list the presets) and ``hexapose robots export NAME``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from .common import UrlOpt, call_remote, console, fail, remote, write_file

robots_cli = typer.Typer(help="robot presets: list them, or export one as an editable file")

HEADER = (
    "# hexapose robot description: {name}\n"
    "# Units: metres (lengths, positions), radians (joint ranges), kg, kg·m², rad/s, rad/s²,\n"
    "# rad/s³, N·m. Frames: body X right, Y forward, Z up; joint angles as in\n"
    "# docs/conventions.md.\n"
    "# Edit and load with --robot FILE (or send it as `robot` in an API request).\n"
)


@robots_cli.callback(invoke_without_command=True)
def robots(ctx: typer.Context, url: UrlOpt = None) -> None:
    """List the robot presets."""
    if ctx.invoked_subcommand is not None:
        return
    from planners import Robot

    from .. import service

    table = Table("name", "description", "mass (kg)", "links l1/l2/l3 (mm)")
    if url:
        with remote(url) as c:
            summaries = call_remote(c.robots)
            details = {s.name: call_remote(c.robot, s.name) for s in summaries}
    else:
        summaries = service.robots()
        details = {s.name: service.robot_description(s.name) for s in summaries}
    for s in summaries:
        links = "/".join(
            f"{v * 1000:.1f}" for v in Robot.model_validate(details[s.name]).link_lengths
        )
        table.add_row(s.name, s.description, f"{s.mass_kg:.3g}", links)
    console.print(table)


@robots_cli.command("export")
def robots_export(
    name: Annotated[str, typer.Argument(help="preset name")],
    out: Annotated[Path | None, typer.Option(help="file to write (default NAME.yaml)")] = None,
    url: UrlOpt = None,
) -> None:
    """Write a preset as an editable YAML file (SI units, stated in its header)."""
    import yaml

    from planners import PRESETS

    from .. import service

    data: dict[str, Any]
    if url:
        with remote(url) as c:
            names = [s.name for s in call_remote(c.robots)]
            if name not in names:
                fail(f"NAME: unknown preset (got {name!r}); presets are {', '.join(names)}")
            data = call_remote(c.robot, name)
    else:
        if name not in PRESETS:
            fail(f"NAME: unknown preset (got {name!r}); presets are {', '.join(sorted(PRESETS))}")
        data = service.robot_description(name)
    path = out or Path(f"{name}.yaml")
    body = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    write_file("--out", path, HEADER.format(name=name) + body)
    console.print(f"wrote {path}")
