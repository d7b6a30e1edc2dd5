"""The feasibility report as a table with units, and what a figure marks as binding."""

from __future__ import annotations

from hexapose_client import models as m
from rich.table import Column, Table

from planners.report import RATE_CHECKS, Check

from .common import console

UNITS: dict[str, str] = {
    Check.REACHABILITY: "",
    Check.JOINT_POSITION: "rad",
    Check.SERVO_RANGE: "tick or µs",
    Check.JOINT_VELOCITY: "rad/s",
    Check.JOINT_ACCELERATION: "rad/s²",
    Check.JOINT_JERK: "rad/s³",
    Check.JOINT_TORQUE: "N·m",
    Check.TORQUE_SPEED: "N·m",
    Check.SINGULARITY: "",
    Check.STABILITY: "m",
    Check.FOOT_DRIFT: "m",
    Check.CONSISTENCY: "rad/s or rad/s²",
    Check.FORCE_BALANCE: "N or N·m",
    Check.FRICTION_CONE: "N",
}


def _g(v: float | None) -> str:
    return "—" if v is None else f"{v:.4g}"


def print_report(resp: m.PlanResponse) -> None:
    colour = "green" if resp.status == "ok" else "red"
    console.print(
        f"[bold]{resp.backend}[/bold]: [{colour}]{resp.status}[/{colour}] {resp.message}",
        soft_wrap=True,
    )
    T = resp.details.get("T")
    if T is not None:
        binding = (resp.details.get("bounds") or {}).get("binding") or {}
        text = f"T = {T:.4f} s"
        if binding:
            text += f"; binding: {binding.get('limit')} {binding.get('joint') or ''}"
        console.print(text)
    if resp.report is None:
        return
    table = Table(
        Column("check", no_wrap=True),
        "status",
        Column("worst at", no_wrap=True),
        "t (s)",
        "value",
        "limit",
        Column("unit", no_wrap=True),
        "ratio",
        "failed samples",
    )
    for c in resp.report.checks:
        w = c.worst
        st = {"passed": "[green]passed[/green]", "failed": "[red]failed[/red]"}.get(
            c.status, c.status
        )
        unit = UNITS.get(c.name, "")
        if w is None:
            table.add_row(c.name, st, "", "", "", "", unit, "", "")
            continue
        table.add_row(
            c.name,
            st,
            w.joint or w.leg or "",
            f"{w.time:.3f}",
            _g(w.value),
            _g(w.limit),
            unit,
            _g(w.ratio),
            f"{c.n_failed}/{c.n_samples}",
        )
    console.print(table, overflow="fold")
    console.print("ratio: share of the limit used (> 1 fails); torques quasi-static")


def binding_mark(resp: m.PlanResponse) -> tuple[float, str] | None:
    """Where a figure marks the plan's binding instant: the quintic's binding limit, else the
    rate check closest to its limit."""
    T = resp.details.get("T")
    b = (resp.details.get("bounds") or {}).get("binding") or {}
    if T is not None and b.get("tau") is not None and b.get("joint"):
        return float(b["tau"]) * float(T), f"binding {b['limit']} of {b['joint']}"
    if resp.report is None:
        return None
    rated = [
        (c, c.worst)
        for c in resp.report.checks
        if c.worst is not None and c.worst.ratio is not None and c.name in RATE_CHECKS
    ]
    if not rated:
        return None
    c, w = max(rated, key=lambda cw: cw[1].ratio or 0.0)
    return w.time, f"highest {c.name} of {w.joint}"


def title(resp: m.PlanResponse, what: str) -> str:
    T = resp.details.get("T")
    t = f", T = {T:.4f} s" if isinstance(T, int | float) else ""
    return f"{resp.backend}: {what}{t}: {resp.status}"
