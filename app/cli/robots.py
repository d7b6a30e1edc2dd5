"""``hexapose robots`` (list the presets), ``hexapose robots export NAME`` and ``hexapose robots
import FILE.urdf``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from .common import (
    UrlOpt,
    call_remote,
    console,
    fail,
    first_error,
    numbers,
    remote,
    through,
    write_file,
)

robots_cli = typer.Typer(
    help="robot presets: list them, export one as an editable file, or import a URDF"
)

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


@robots_cli.command("import")
def robots_import(
    urdf: Annotated[Path, typer.Argument(help="the robot's URDF file")],
    yaml_out: Annotated[
        Path | None, typer.Option("--yaml", help="write the description to this YAML file")
    ] = None,
    foot: Annotated[
        str | None, typer.Option(help="x,y,z of the foot in each tibia link's frame, metres")
    ] = None,
    body_link: Annotated[str | None, typer.Option(help="the body link, if ambiguous")] = None,
    name: Annotated[str | None, typer.Option(help="the robot's name")] = None,
    url: UrlOpt = None,
) -> None:
    """Import a hexapod from its URDF: print what was found (legs, joints, lengths, limits,
    vendor zeros and signs) and warn about what was assumed."""
    import yaml
    from hexapose_client import models as m

    try:
        text = urdf.read_text()
    except OSError as e:
        fail(f"URDF: cannot read {urdf} ({e.strerror})")
    try:
        req = m.RobotImportRequest(
            urdf=text,
            foot=None if foot is None else numbers("--foot", foot, 3),
            body_link=body_link,
            name=name,
        )
    except ValueError as e:
        fail(first_error(e))
    res: m.RobotImportResponse = through("import_robot", req, url)
    _print_import(res)
    if yaml_out is not None:
        body = yaml.safe_dump(res.robot, sort_keys=False, allow_unicode=True)
        write_file("--yaml", yaml_out, HEADER.format(name=res.robot["name"]) + body)
        console.print(f"wrote {yaml_out}")


def _print_import(res: Any) -> None:
    import math

    robot = res.robot
    links = robot["links"]
    console.print(
        f"{robot['name']}: body link {res.body_link}, links l1/l2/l3 "
        f"{links['coxa'] * 1e3:.2f}/{links['femur'] * 1e3:.2f}/{links['tibia'] * 1e3:.2f} mm, "
        f"mass {robot['mass']:.3f} kg"
    )
    table = Table("leg", "joint", "URDF joint", "range (deg)", "zero (deg)", "sign")
    for leg in robot["legs"]:
        for k, joint in enumerate(("coxa", "femur", "tibia")):
            full = f"{leg['name']}.{joint}"
            zero = robot["joint_zero"][full]
            rng = leg[joint]
            table.add_row(
                leg["name"] if k == 0 else "",
                joint,
                robot["joint_names"][full],
                f"{math.degrees(rng['min']):.1f} … {math.degrees(rng['max']):.1f}",
                f"{math.degrees(zero['zero']):.2f}",
                f"{zero['sign']:+d}",
            )
    console.print(table)
    for w in res.warnings:
        console.print(f"[yellow]assumed:[/yellow] {w}")
