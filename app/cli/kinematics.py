"""``hexapose fk`` and ``hexapose ik``: one leg's kinematics (degrees at this edge)."""

from __future__ import annotations

import math
from typing import Annotated

import typer
from hexapose_client import models as m
from rich.table import Table

from planners import JOINT_NAMES

from .common import (
    RobotOpt,
    UrlOpt,
    console,
    leg_name,
    numbers,
    robot_ref,
    through,
)


def fk_cmd(
    leg: Annotated[str, typer.Option(help="leg name, e.g. RF")],
    q: Annotated[str, typer.Option(help="coxa,femur,tibia in degrees")],
    robot: RobotOpt = "phantomx",
    url: UrlOpt = None,
) -> None:
    """Foot position of one leg for joint angles (hip, body frames; metres)."""
    leg = leg_name(leg)
    angles = dict(zip(JOINT_NAMES, (math.radians(a) for a in numbers("--q", q, 3)), strict=True))
    req = m.FKRequest(robot=robot_ref(robot), q={leg: m.JointValues(**angles)})  # type: ignore[dict-item]
    foot = through("fk", req, url).feet[leg]
    table = Table("frame", "x (m)", "y (m)", "z (m)", title=f"{leg} foot")
    for name, v in (("hip", foot.hip), ("body", foot.body)):
        table.add_row(name, *(f"{c:.5f}" for c in v))
    console.print(table)


def ik_cmd(
    leg: Annotated[str, typer.Option(help="leg name, e.g. RF")],
    foot: Annotated[str, typer.Option(help="x,y,z of the foot in the leg's hip frame, metres")],
    robot: RobotOpt = "phantomx",
    url: UrlOpt = None,
) -> None:
    """Joint angles of one leg for a foot point in its hip frame (degrees)."""
    leg = leg_name(leg)
    p = numbers("--foot", foot, 3)
    req = m.IKRequest(robot=robot_ref(robot), feet_hip={leg: p})  # type: ignore[dict-item]
    sol = through("ik", req, url).legs[leg]
    if sol.q is None:
        console.print(f"{leg}: [red]unreachable[/red] ({sol.reason})")
        raise typer.Exit(1)
    table = Table("joint", "angle (deg)", title=f"{leg}: {sol.reason}")
    for j in JOINT_NAMES:
        bad = f"{leg}.{j}" in sol.violated_joints
        angle = f"{math.degrees(getattr(sol.q, j)):.3f}"
        table.add_row(j, angle + (" [red](outside its limits)[/red]" if bad else ""))
    console.print(table)
    raise typer.Exit(0 if sol.within_limits else 1)
