"""``hexapose simulate``: a plan replayed on the physics model, with a figure."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from hexapose_client import models as m
from rich.table import Table

from .common import (
    BudgetOpt,
    Goal,
    LiftOpt,
    PitchOpt,
    RobotOpt,
    RollOpt,
    SupportOpt,
    UrlOpt,
    YawOpt,
    call_remote,
    console,
    local,
    remote,
    write_file,
)
from .plan import plan_request


def simulate_cmd(
    yaw: YawOpt = 0.0,
    pitch: PitchOpt = 0.0,
    roll: RollOpt = 0.0,
    lift: LiftOpt = 0.0,
    robot: RobotOpt = "phantomx",
    backend: Annotated[str, typer.Option(help="planning back-end (see /v1/backends)")] = "quintic",
    duration: Annotated[float | None, typer.Option(help="fixed T, seconds")] = None,
    support: SupportOpt = None,
    feedforward: Annotated[
        bool, typer.Option("--feedforward/--no-feedforward", help="add the predicted torques")
    ] = False,
    torque_speed: Annotated[
        bool, typer.Option("--torque-speed/--no-torque-speed", help="obey the torque-speed line")
    ] = False,
    plot: Annotated[
        Path | None, typer.Option(help="write a PNG: planned vs simulated angles, torques")
    ] = None,
    budget: BudgetOpt = None,
    url: UrlOpt = None,
) -> None:
    """Plan a posture transition, replay it on a MuJoCo model of the robot and print what the
    body did. Exit 1 when there is nothing to replay or the plan is not ok."""
    spec = m.SimulationSpec(
        servos=m.ServoGains(feedforward=feedforward, torque_speed=torque_speed),
        series=plot is not None,
    )
    shared = {"duration": duration, "budget_s": budget}
    req = plan_request(
        Goal(yaw, pitch, roll, 0.0, 0.0, lift),
        robot,
        backend,
        shared,
        support,
        "none",
        cls=m.SimulateRequest,
        simulation=spec,
    )
    if url:
        with remote(url) as c:
            resp: m.SimulateResponse = call_remote(c.simulate, req)
    else:
        from .. import service
        from ..settings import Settings

        resp = local(service.simulate, req, Settings())
    console.print(f"{resp.plan.backend}: {resp.plan.status} {resp.plan.message}")
    sim = resp.simulation
    if sim is None:
        console.print(f"[red]not simulated[/red]: {resp.message}")
        raise typer.Exit(1)
    _print_simulation(sim)
    if plot is not None:
        _plot(sim, resp.plan.backend, plot)
    if resp.plan.status != "ok":
        raise typer.Exit(1)


def _print_simulation(sim: m.SimulationReport) -> None:
    table = Table(
        "simulated", "value", title=f"{sim.steps} steps, {sim.realtime_factor:.0f}× real time"
    )
    rows = [
        ("peak body angular acceleration", f"{sim.peak_angular_acceleration:.2f} rad/s²"),
        (
            "body attitude error, RMS / max",
            f"{np.degrees(sim.euler_rms):.3f}° / {np.degrees(sim.euler_max):.3f}°",
        ),
        (
            "body position error, RMS / max",
            f"{sim.position_rms * 1e3:.2f} / {sim.position_max * 1e3:.2f} mm",
        ),
        (
            "residual oscillation (hold, peak to peak)",
            f"{np.degrees(sim.residual_oscillation):.3f}°",
        ),
        ("largest foot slip", f"{max(sim.slip.values()) * 1e3:.3f} mm"),
        ("largest lift-off share", f"{max(sim.lift_off.values()):.1%}"),
        ("deepest a foot sank into the floor", f"{sim.foot_sink * 1e3:.2f} mm"),
        ("time with a joint at its torque limit", f"{sim.saturated:.1%}"),
        ("friction cone use", f"{sim.friction_use:.2f}"),
    ]
    for rule, by_joint in (
        ("minimum-norm", sim.predicted_over_simulated),
        ("stiffness-weighted", sim.stiffness_over_simulated),
    ):
        ratios = [v for v in by_joint.values() if v is not None]
        if ratios:
            span = f"{min(ratios):.2f} … {max(ratios):.2f}, median {np.median(ratios):.2f}"
            rows.append((f"predicted / simulated peak torque ({rule})", span))
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)


def _plot(sim: m.SimulationReport, backend: str, plot: Path) -> None:
    """Planned vs simulated body angles and the simulated torques, as a PNG."""
    from planners.plot import simulation_png

    if sim.series is None:
        return
    s = sim.series
    png = simulation_png(
        np.array(s.times),
        np.array(s.euler),
        np.array(s.planned_euler),
        np.array(s.torque),
        np.array(s.predicted_torque),
        list(sim.peak_torque),
        f"{backend}: simulated on MuJoCo",
    )
    write_file("--plot", plot, png)
    console.print(f"wrote {plot}")
