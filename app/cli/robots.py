"""``hexapose robots`` (list the presets) and ``hexapose robots export NAME``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from .common import console, fail

robots_cli = typer.Typer(help="robot presets: list them, or export one as an editable file")

HEADER = (
    "# hexapose robot description: {name}\n"
    "# Units: metres (lengths, positions), radians (joint ranges), kg, kg·m², rad/s, rad/s²,\n"
    "# rad/s³, N·m. Frames: body X right, Y forward, Z up; joint angles as in\n"
    "# docs/conventions.md.\n"
    "# Edit and load with --robot FILE (or send it as `robot` in an API request).\n"
)


@robots_cli.callback(invoke_without_command=True)
def robots(ctx: typer.Context) -> None:
    """List the robot presets."""
    if ctx.invoked_subcommand is not None:
        return
    from planners import PRESETS, get_preset

    table = Table("name", "description", "mass (kg)", "links l1/l2/l3 (mm)")
    for name in sorted(PRESETS):
        r = get_preset(name)
        links = "/".join(f"{v * 1000:.1f}" for v in r.link_lengths)
        table.add_row(name, r.description, f"{r.mass:.3g}", links)
    console.print(table)


@robots_cli.command("export")
def robots_export(
    name: Annotated[str, typer.Argument(help="preset name")],
    out: Annotated[Path | None, typer.Option(help="file to write (default NAME.yaml)")] = None,
) -> None:
    """Write a preset as an editable YAML file (SI units, stated in its header)."""
    import yaml

    from planners import PRESETS, get_preset

    if name not in PRESETS:
        fail(f"unknown preset {name!r}; presets are {', '.join(sorted(PRESETS))}")
    path = out or Path(f"{name}.yaml")
    body = yaml.safe_dump(get_preset(name).to_dict(), sort_keys=False, allow_unicode=True)
    path.write_text(HEADER.format(name=name) + body)
    console.print(f"wrote {path}")
