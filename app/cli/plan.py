"""``hexapose plan`` and ``hexapose compare``: a posture transition, its report and files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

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
    backend_values,
    call_remote,
    console,
    emit,
    fail,
    finite,
    first_error,
    load_robot,
    local,
    remote,
    robot_ref,
    support_legs,
)
from .files import figure_from_outcome, figure_from_response, joined, write_outputs
from .report import print_report

NPointsOpt = Annotated[
    int | None,
    typer.Option(help="output samples instead of --dt (both ends included, the last at T)"),
]
OnInfeasibleOpt = Annotated[
    str,
    typer.Option(
        help="report (a goal out of reach is infeasible) or closest (plan to the farthest "
        "feasible pose of the motion)"
    ),
]


def plan_request(
    goal: Goal,
    robot: str,
    backend: str,
    shared: dict[str, Any],
    support: str | None,
    output: str,
    cls: type[m.PlanRequest] = m.PlanRequest,
    **extra: Any,
) -> m.PlanRequest:
    """The API request of a command's options (``shared``: path, duration, dt and every
    back-end option by name)."""
    goal.check()
    finite("--duration", shared.get("duration"), positive=True)
    finite("--dt", shared.get("dt"), positive=True)
    if shared.get("path", "euler") not in ("euler", "geodesic"):
        fail(f"--path: must be euler or geodesic (got {shared['path']!r})")
    if shared.get("on_infeasible", "report") not in ("report", "closest"):
        fail(f"--on-infeasible: must be report or closest (got {shared['on_infeasible']!r})")
    r = load_robot(robot)
    try:
        return cls(
            robot=robot_ref(robot),
            stance=m.StanceSpec(support=support_legs(support)),  # type: ignore[arg-type]
            goal=goal.pose(r),
            backend=backend,
            options=m.PlanOptions(**{k: v for k, v in shared.items() if v is not None}),
            output=output,  # type: ignore[arg-type]
            **extra,
        )
    except ValueError as e:  # pydantic's ValidationError is a ValueError
        fail(first_error(e))


def _run(req: m.PlanRequest, url: str | None, robot: str, what: str) -> tuple[Any, Any, Any]:
    """(response, figure data, start-state source) of one plan, remote or in-process."""
    if url:
        with remote(url) as c:
            resp = call_remote(c.plan, req)
        return resp, figure_from_response(resp, load_robot(robot), what), resp
    from .. import service
    from ..settings import Settings

    try:
        out = local(service.plan, req, Settings())
    except (ValueError, KeyError) as e:
        fail(str(e.args[0]) if e.args else str(e))
    return out.response, figure_from_outcome(out, what), out.result


def _start_model(st: Any) -> m.StartState:
    if isinstance(st, m.StartState):
        return st
    return m.StartState(
        **{k: [float(v) for v in getattr(st, k)] for k in m.StartState.model_fields}
    )


def _retarget(
    first: tuple[Any, Any, Any],
    at: float,
    goal: Goal,
    backend: str,
    req: m.PlanRequest,
    url: str | None,
    robot: str,
    what: str,
) -> tuple[Any, Any]:
    """A second plan from the first one's state at ``at``; the figure joins both."""
    resp, data, source = first
    finite("--retarget-at", at, positive=True)
    if resp.status != "ok":
        fail("--retarget-at: the first plan is not ok; nothing to retarget from")
    try:
        start = source.state_at(at)
    except ValueError as e:
        fail(f"--retarget-at: {e}")
    options = req.options.model_copy(update={"duration": None})
    req2 = req.model_copy(
        update={
            "start": _start_model(start),
            "goal": goal.pose(load_robot(robot)),
            "backend": backend,
            "options": options,
        }
    )
    resp2, data2, _ = _run(req2, url, robot, "")
    console.print(f"[bold]retarget at t = {at:g} s[/bold] to {goal.text()}")
    print_report(resp2)
    data = joined(data, data2, at, resp2, goal.text())
    return (resp2 if resp2.status != "ok" else resp), data


def plan_cmd(
    yaw: YawOpt = 0.0,
    pitch: PitchOpt = 0.0,
    roll: RollOpt = 0.0,
    lift: LiftOpt = 0.0,
    dx: Annotated[float, typer.Option(help="body translation right, metres")] = 0.0,
    dy: Annotated[float, typer.Option(help="body translation forward, metres")] = 0.0,
    robot: RobotOpt = "phantomx",
    backend: Annotated[str, typer.Option(help="planning back-end (see /v1/backends)")] = "quintic",
    path: Annotated[str, typer.Option(help="euler or geodesic")] = "euler",
    duration: Annotated[float | None, typer.Option(help="fixed T, seconds")] = None,
    dt: Annotated[float, typer.Option(help="output sample period, seconds")] = 0.01,
    n_points: NPointsOpt = None,
    on_infeasible: OnInfeasibleOpt = "report",
    support: SupportOpt = None,
    budget: BudgetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the API's JSON response")] = False,
    plot: Annotated[Path | None, typer.Option(help="write a PNG of the joints vs limits")] = None,
    csv: Annotated[Path | None, typer.Option(help="write the joint trajectory as CSV")] = None,
    npz: Annotated[Path | None, typer.Option(help="write the joint trajectory as .npz")] = None,
    url: UrlOpt = None,
    retarget_at: Annotated[
        float | None, typer.Option(help="switch to a new goal at this time (s) of the plan")
    ] = None,
    then_yaw: Annotated[float | None, typer.Option(help="new goal yaw, degrees")] = None,
    then_pitch: Annotated[float | None, typer.Option(help="new goal pitch, degrees")] = None,
    then_roll: Annotated[float | None, typer.Option(help="new goal roll, degrees")] = None,
    then_backend: Annotated[
        str, typer.Option(help="back-end of the second piece (needs a moving start)")
    ] = "ruckig",
    **backend_options: Any,
) -> None:
    """Plan a posture transition from the standing pose and print the feasibility report.

    Every back-end's own options are flags too (e.g. --objective, --nodes of optimal).
    With --retarget-at T and --then-yaw/--then-pitch/--then-roll the plan is interrupted at T by
    a new goal: a second plan starts from the first one's state at T (pose, rates and
    accelerations), and --plot draws both pieces joined."""
    goal = Goal(yaw, pitch, roll, dx, dy, lift)
    wants_traj = plot is not None or csv is not None or npz is not None
    retarget = retarget_at is not None
    if (wants_traj or retarget) and url:
        output = "both"
    else:
        output = "columns" if (as_json or wants_traj or retarget) else "none"
    finite("--budget", budget, positive=True)
    shared = {
        "path": path,
        "duration": duration,
        "dt": dt if n_points is None else None,  # one or the other
        "n_points": n_points,
        "on_infeasible": on_infeasible,
        "budget_s": budget,
        **backend_values(backend_options),
    }
    req = plan_request(goal, robot, backend, shared, support, output)
    what = f"{robot}, goal {goal.text()}"
    first = _run(req, url, robot, what)
    resp, data = first[0], first[1]
    if as_json:
        emit(resp.model_dump_json(indent=2, exclude_none=True))
    else:
        print_report(resp)
    if retarget_at is not None:
        new = Goal(
            yaw if then_yaw is None else then_yaw,
            pitch if then_pitch is None else then_pitch,
            roll if then_roll is None else then_roll,
            dx,
            dy,
            lift,
        )
        resp, data = _retarget(first, retarget_at, new, then_backend, req, url, robot, what)
    write_outputs(resp, data, plot, csv, npz)
    raise typer.Exit(0 if resp.status == "ok" else 1)


def compare_cmd(
    yaw: YawOpt = 0.0,
    pitch: PitchOpt = 0.0,
    roll: RollOpt = 0.0,
    lift: LiftOpt = 0.0,
    robot: RobotOpt = "phantomx",
    backends: Annotated[str | None, typer.Option(help="comma-separated back-ends")] = None,
    path: Annotated[str, typer.Option(help="euler or geodesic")] = "euler",
    support: SupportOpt = None,
    budget: BudgetOpt = None,
    url: UrlOpt = None,
    **backend_options: Any,
) -> None:
    """Run one request on several back-ends and print their metrics side by side (the budget
    is shared: each back-end gets an equal share of what is left)."""
    finite("--budget", budget, positive=True)
    names = None if backends is None else [b.strip() for b in backends.split(",") if b.strip()]
    extra: dict[str, Any] = {} if names is None else {"backends": names}
    shared = {"path": path, "budget_s": budget, **backend_values(backend_options)}
    goal = Goal(yaw, pitch, roll, 0.0, 0.0, lift)
    req = plan_request(goal, robot, "quintic", shared, support, "none", m.CompareRequest, **extra)
    if url:
        with remote(url) as c:
            out = call_remote(c.compare, req)
    else:
        from .. import service
        from ..settings import Settings

        out = local(service.compare, req, Settings(compute="thread"))
    table = Table(
        "backend",
        "status",
        "T (s)",
        "peak v/limit",
        "RMS jerk (rad/s³)",
        "energy (J)",
        "min margin (mm)",
        "compute (ms)",
        title="compare",
    )

    def f(v: float | None, fmt: str, scale: float = 1.0) -> str:
        return "" if v is None else format(v * scale, fmt)

    for r in out.rows:
        table.add_row(
            r.backend,
            r.status,
            f(r.duration_s, ".4f"),
            f(r.peak_velocity_ratio, ".3f"),
            f(r.rms_jerk, ".4g"),
            f(r.energy_j, ".4g"),
            f(r.min_stability_margin_m, ".1f", 1e3),
            f(r.compute_time_s, ".1f", 1e3),
        )
    console.print(table)
