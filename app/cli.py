"""The ``hexapose`` command line. Degrees at this edge only; SI inside.

Every command runs in-process by default; with ``--url`` (or ``HEXAPOSE_URL``) it asks a running
service through the SDK instead, and prints the same. Exit codes: 0 ok, 1 a plan that is not ok
(infeasible, limits too tight, …), 2 bad input (one line on stderr naming the option).
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from hexapose_client import models as m
from rich.console import Console
from rich.table import Column, Table

from planners import JOINT_NAMES, LEG_NAMES, Robot

cli = typer.Typer(
    help="hexapose: steady posture transitions for hexapods",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
robots_cli = typer.Typer(help="robot presets: list them, or export one as an editable file")
cli.add_typer(robots_cli, name="robots")
# piped output (files, CI logs) gets a wide table rather than rich's 80-column default
console = Console(width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160)

UrlOpt = Annotated[
    str | None,
    typer.Option("--url", envvar="HEXAPOSE_URL", help="use a running service (else in-process)"),
]
RobotOpt = Annotated[str, typer.Option(help="preset name or a YAML/JSON robot file")]
SupportOpt = Annotated[str | None, typer.Option(help="support legs, e.g. RF,RR,LM (default all)")]


def fail(msg: str) -> NoReturn:
    """One clear line on stderr, exit code 2."""
    err_console.print(f"[red]error:[/red] {msg}", soft_wrap=True, highlight=False)
    raise typer.Exit(2)


def _finite(name: str, v: float | None, *, positive: bool = False) -> None:
    if v is None:
        return
    if not math.isfinite(v):
        fail(f"{name} must be a finite number, got {v}")
    if positive and v <= 0:
        fail(f"{name} must be > 0, got {v:g}")


def _support(support: str | None) -> list[str] | None:
    if support is None:
        return None
    legs = [s.strip().upper() for s in support.split(",") if s.strip()]
    bad = [leg for leg in legs if leg not in LEG_NAMES]
    if bad:
        fail(f"--support: unknown legs {bad}; legs are {','.join(LEG_NAMES)}")
    if len(legs) < 3 or len(set(legs)) != len(legs):
        fail(f"--support needs at least 3 distinct legs, got {support!r}")
    return legs


def _load_robot(ref: str) -> Robot:
    from pydantic import ValidationError

    from planners import PRESETS, get_preset

    p = Path(ref)
    if ref in PRESETS:
        return get_preset(ref)
    if p.suffix.lower() not in (".yaml", ".yml", ".json"):
        fail(f"--robot: {ref!r} is neither a preset ({', '.join(sorted(PRESETS))}) nor a "
             ".yaml/.yml/.json file")  # fmt: skip
    if not p.is_file():
        fail(f"--robot: no such file {ref!r}")
    try:
        return Robot.load(p)
    except ValidationError as e:
        errs = e.errors()
        where = ".".join(str(x) for x in errs[0]["loc"]) or "(top level)"
        more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
        fail(f"--robot {ref}: {where}: {errs[0]['msg']}{more}")
    except (OSError, ValueError) as e:  # unreadable, or not YAML/JSON
        fail(f"--robot {ref}: {e}")


def _robot_ref(ref: str) -> str | dict[str, Any]:
    from planners import PRESETS

    if ref in PRESETS:
        return ref
    data: dict[str, Any] = json.loads(_load_robot(ref).model_dump_json())
    return data


@dataclass(frozen=True)
class _Pose:
    yaw: float
    pitch: float
    roll: float
    dx: float
    dy: float
    lift: float

    def check(self) -> None:
        for name in ("yaw", "pitch", "roll", "dx", "dy", "lift"):
            _finite(f"--{name}", getattr(self, name))

    def goal(self, robot: Robot) -> m.Pose:
        p = robot.default_body_position + [self.dx, self.dy, self.lift]
        return m.Pose(euler=[math.radians(a) for a in (self.yaw, self.pitch, self.roll)],
                      position=[float(v) for v in p])  # fmt: skip


def _plan_request(
    pose: _Pose, robot: str, backend: str, path: str, duration: float | None, dt: float,
    support: str | None, output: str, cls: type[m.PlanRequest] = m.PlanRequest,
    objective: str = "min_jerk", **extra: Any,
) -> m.PlanRequest:  # fmt: skip
    pose.check()
    _finite("--duration", duration, positive=True)
    _finite("--dt", dt, positive=True)
    if path not in ("euler", "geodesic"):
        fail(f"--path must be euler or geodesic, got {path!r}")
    r = _load_robot(robot)
    try:
        return cls(
            robot=_robot_ref(robot),
            stance=m.StanceSpec(support=_support(support)),  # type: ignore[arg-type]
            goal=pose.goal(r),
            backend=backend,
            options=m.PlanOptions(
                path=path,  # type: ignore[arg-type]
                duration=duration,
                dt=dt,
                objective=objective,  # type: ignore[arg-type]
            ),
            output=output,  # type: ignore[arg-type]
            **extra,
        )
    except ValueError as e:  # pydantic's ValidationError is a ValueError
        fail(_first_error(e))


def _first_error(e: Exception) -> str:
    errors = getattr(e, "errors", None)
    if callable(errors):
        errors = errors()
    if isinstance(errors, list) and errors:
        first = errors[0]
        loc = ".".join(str(x) for x in first.get("loc", []) if x != "body")
        return f"{loc}: {first.get('msg')}" + (
            f" (input {first.get('input')!r})" if first.get("input") is not None else ""
        )
    return str(e)


def _local_plan(req: m.PlanRequest) -> tuple[m.PlanResponse, Any, Any]:
    """Plan in-process: (API response, PlanResult, PlanningProblem)."""
    from planners.planning import plan

    from .convert import RequestError, build_problem, plan_response, sample_cap_error
    from .settings import Settings

    try:
        problem = build_problem(req, Settings())
        res = plan(problem, req.backend)
    except RequestError as e:
        fail(_first_error(e))
    except (ValueError, KeyError) as e:
        from planners.planning import SampleCapError

        if isinstance(e, SampleCapError):
            fail(_first_error(sample_cap_error(e)))
        fail(str(e.args[0]) if e.args else str(e))
    return plan_response(res, req.output, problem), res, problem


def _remote(url: str) -> Any:
    from hexapose_client import Client

    return Client(url, api_key=os.environ.get("HEXAPOSE_API_KEY") or None)


def _call_remote(fn: Any, *args: Any) -> Any:
    from hexapose_client import APIConnectionError, APIStatusError, UnprocessableEntityError

    try:
        return fn(*args)
    except UnprocessableEntityError as e:
        fail(f"{e.field}: {e.errors[0].get('msg') if e.errors else e}")
    except APIStatusError as e:
        fail(f"the service answered {e.status_code}: {e}")
    except APIConnectionError as e:
        fail(f"cannot reach the service: {e}")


_PlanOpts = dict[str, Any]


@cli.command()
def serve(
    host: Annotated[str | None, typer.Option(help="interface (default HEXAPOSE_HOST)")] = None,
    port: Annotated[int | None, typer.Option(help="TCP port (default HEXAPOSE_PORT)")] = None,
    workers: Annotated[int, typer.Option(help="uvicorn worker processes")] = 1,
    log_level: Annotated[str, typer.Option(help="uvicorn log level")] = "info",
) -> None:
    """Start the HTTP service (default robot phantomx; no configuration needed)."""
    import uvicorn

    from .settings import Settings

    try:
        s = Settings()
    except ValueError as e:
        fail(f"settings: {_first_error(e)}")
    uvicorn.run("app.main:app", host=host or s.host, port=port or s.port, workers=workers,
                log_level=log_level, server_header=False)  # fmt: skip


@cli.command("plan")
def plan_cmd(
    yaw: Annotated[float, typer.Option(help="goal yaw ψ, degrees")] = 0.0,
    pitch: Annotated[float, typer.Option(help="goal pitch θ (about Y, sideways), degrees")] = 0.0,
    roll: Annotated[float, typer.Option(help="goal roll φ (about X, nose up/down), deg")] = 0.0,
    lift: Annotated[float, typer.Option(help="body translation up, metres")] = 0.0,
    dx: Annotated[float, typer.Option(help="body translation right, metres")] = 0.0,
    dy: Annotated[float, typer.Option(help="body translation forward, metres")] = 0.0,
    robot: RobotOpt = "phantomx",
    backend: Annotated[str, typer.Option(help="planning back-end (see /v1/backends)")] = "quintic",
    path: Annotated[str, typer.Option(help="euler or geodesic")] = "euler",
    duration: Annotated[float | None, typer.Option(help="fixed T, seconds")] = None,
    dt: Annotated[float, typer.Option(help="output sample period, seconds")] = 0.01,
    objective: Annotated[
        str, typer.Option(help="optimal back-end: min_jerk, min_energy or min_time")
    ] = "min_jerk",
    support: SupportOpt = None,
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
) -> None:
    """Plan a posture transition from the standing pose and print the feasibility report.

    With --retarget-at T and --then-yaw/--then-pitch/--then-roll the plan is interrupted at T by
    a new goal: a second plan starts from the first one's state at T (pose, rates and
    accelerations), and --plot draws both pieces joined."""
    pose = _Pose(yaw, pitch, roll, dx, dy, lift)
    wants_traj = plot is not None or csv is not None or npz is not None
    retarget = retarget_at is not None
    output = "both" if ((wants_traj or retarget) and url) else (
        "columns" if (as_json or wants_traj or retarget) else "none")  # fmt: skip
    req = _plan_request(pose, robot, backend, path, duration, dt, support, output,
                        objective=objective)  # fmt: skip
    what = f"{robot}, goal {_goal_text(pose)}"
    if url:
        with _remote(url) as c:
            resp = _call_remote(c.plan, req)
        data = _figure_from_response(resp, _load_robot(robot), what)
    else:
        resp, res, problem = _local_plan(req)
        data = _figure_from_result(res, problem, what)
    if as_json:
        typer.echo(resp.model_dump_json(indent=2, exclude_none=True))
    else:
        _print_report(resp)
    if retarget:
        assert retarget_at is not None
        _finite("--retarget-at", retarget_at, positive=True)
        new = _Pose(pose.yaw if then_yaw is None else then_yaw,
                    pose.pitch if then_pitch is None else then_pitch,
                    pose.roll if then_roll is None else then_roll, dx, dy, lift)  # fmt: skip
        if resp.status != "ok":
            fail("--retarget-at: the first plan is not ok; nothing to retarget from")
        try:
            start = res.state_at(retarget_at) if not url else resp.state_at(retarget_at)
        except ValueError as e:
            fail(f"--retarget-at: {e}")
        start_model = start if isinstance(start, m.StartState) else _start_model(start)
        req2 = _plan_request(new, robot, then_backend, path, None, dt, support, output)
        req2 = req2.model_copy(update={"start": start_model})
        if url:
            with _remote(url) as c:
                resp2 = _call_remote(c.plan, req2)
            data2 = _figure_from_response(resp2, _load_robot(robot), "")
        else:
            resp2, res2, problem2 = _local_plan(req2)
            data2 = _figure_from_result(res2, problem2, "")
        console.print(f"[bold]retarget at t = {retarget_at:g} s[/bold] to {_goal_text(new)}")
        _print_report(resp2)
        data = _joined(data, data2, retarget_at, resp2, what, _goal_text(new))
        resp = resp2 if resp2.status != "ok" else resp
    _write_outputs(resp, data, plot, csv, npz)
    raise typer.Exit(0 if resp.status == "ok" else 1)


def _start_model(st: Any) -> m.StartState:
    return m.StartState(
        position=[float(v) for v in st.position], euler=[float(v) for v in st.euler],
        velocity=[float(v) for v in st.velocity], acceleration=[float(v) for v in st.acceleration],
        omega=[float(v) for v in st.omega], omega_dot=[float(v) for v in st.omega_dot],
    )  # fmt: skip


def _joined(a: Any, b: Any, t_r: float, resp2: m.PlanResponse, what: str, then: str) -> Any:
    """The first piece up to t_r followed by the second, shifted to start at t_r."""
    if a is None or b is None:
        return b or a
    import numpy as np

    from planners.plot import PlanFigure

    keep = a.t < t_r - 1e-12
    cat = {k: np.concatenate([getattr(a, k)[keep], getattr(b, k)]) for k in
           ("q", "qd", "qdd", "tau")}  # fmt: skip
    t = np.concatenate([a.t[keep], b.t + t_r])
    title = f"{a.title}; retargeted at {t_r:g} s to {then} ({resp2.backend}: {resp2.status})"
    return PlanFigure(t, cat["q"], cat["qd"], cat["qdd"], cat["tau"], a.support, a.limits, title,
                      (t_r, f"retarget at {t_r:g} s"))  # fmt: skip


@cli.command()
def compare(
    yaw: Annotated[float, typer.Option(help="goal yaw ψ, degrees")] = 0.0,
    pitch: Annotated[float, typer.Option(help="goal pitch θ, degrees")] = 0.0,
    roll: Annotated[float, typer.Option(help="goal roll φ, degrees")] = 0.0,
    lift: Annotated[float, typer.Option(help="body translation up, metres")] = 0.0,
    robot: RobotOpt = "phantomx",
    backends: Annotated[str | None, typer.Option(help="comma-separated back-ends")] = None,
    path: Annotated[str, typer.Option(help="euler or geodesic")] = "euler",
    support: SupportOpt = None,
    url: UrlOpt = None,
) -> None:
    """Run one request on several back-ends and print their metrics side by side."""
    names = None if backends is None else [b.strip() for b in backends.split(",") if b.strip()]
    extra: dict[str, Any] = {} if names is None else {"backends": names}
    pose = _Pose(yaw, pitch, roll, 0.0, 0.0, lift)
    req = _plan_request(pose, robot, "quintic", path, None, 0.01, support, "none",
                        m.CompareRequest, **extra)  # fmt: skip
    assert isinstance(req, m.CompareRequest)
    if url:
        with _remote(url) as c:
            out = _call_remote(c.compare, req)
    else:
        from .convert import RequestError
        from .jobs import compare_job
        from .settings import Settings

        result = compare_job(req.model_dump_json(), Settings(compute="thread"))
        if result.errors is not None:
            fail(_first_error(RequestError.many([(e["loc"][1:], e["msg"], e.get("input"))
                                                 for e in result.errors])))  # fmt: skip
        out = m.CompareResponse.model_validate_json(result.body)
    table = Table("backend", "status", "T (s)", "peak v/limit", "RMS jerk (rad/s³)",
                  "energy (J)", "min margin (mm)", "compute (ms)", title="compare")  # fmt: skip

    def f(v: float | None, fmt: str, scale: float = 1.0) -> str:
        return "" if v is None else format(v * scale, fmt)

    for r in out.rows:
        table.add_row(
            r.backend, r.status, f(r.duration_s, ".4f"), f(r.peak_velocity_ratio, ".3f"),
            f(r.rms_jerk, ".4g"), f(r.energy_j, ".4g"), f(r.min_stability_margin_m, ".1f", 1e3),
            f(r.compute_time_s, ".1f", 1e3),
        )  # fmt: skip
    console.print(table)


@cli.command()
def fk(
    leg: Annotated[str, typer.Option(help="leg name, e.g. RF")],
    q: Annotated[str, typer.Option(help="coxa,femur,tibia in degrees")],
    robot: RobotOpt = "phantomx",
    url: UrlOpt = None,
) -> None:
    """Foot position of one leg for joint angles (hip, body frames; metres)."""
    leg = _leg(leg)
    angles = _numbers("--q", q, 3)
    req = m.FKRequest(robot=_robot_ref(robot), q={leg: m.JointValues(  # type: ignore[dict-item]
        **dict(zip(JOINT_NAMES, (math.radians(a) for a in angles), strict=True)))})  # fmt: skip
    out = _kinematics("fk", req, url)
    foot = out.feet[leg]
    table = Table("frame", "x (m)", "y (m)", "z (m)", title=f"{leg} foot")
    for name, v in (("hip", foot.hip), ("body", foot.body)):
        table.add_row(name, *(f"{c:.5f}" for c in v))
    console.print(table)


@cli.command()
def ik(
    leg: Annotated[str, typer.Option(help="leg name, e.g. RF")],
    foot: Annotated[str, typer.Option(help="x,y,z of the foot in the leg's hip frame, metres")],
    robot: RobotOpt = "phantomx",
    url: UrlOpt = None,
) -> None:
    """Joint angles of one leg for a foot point in its hip frame (degrees)."""
    leg = _leg(leg)
    p = _numbers("--foot", foot, 3)
    req = m.IKRequest(robot=_robot_ref(robot), feet_hip={leg: p})  # type: ignore[dict-item]
    out = _kinematics("ik", req, url)
    sol = out.legs[leg]
    if sol.q is None:
        console.print(f"{leg}: [red]unreachable[/red] ({sol.reason})")
        raise typer.Exit(1)
    qs = [math.degrees(getattr(sol.q, j)) for j in JOINT_NAMES]
    table = Table("joint", "angle (deg)", title=f"{leg}: {sol.reason}")
    for j, v in zip(JOINT_NAMES, qs, strict=True):
        bad = f"{leg}.{j}" in sol.violated_joints
        table.add_row(j, f"{v:.3f}" + (" [red](outside its limits)[/red]" if bad else ""))
    console.print(table)
    raise typer.Exit(0 if sol.within_limits else 1)


def _leg(name: str) -> str:
    leg = name.upper()
    if leg not in LEG_NAMES:
        fail(f"--leg: unknown leg {name!r}; legs are {','.join(LEG_NAMES)}")
    return leg


def _kinematics(op: str, req: Any, url: str | None) -> Any:
    """``fk`` or ``ik`` through the service (``url``) or in-process, with the same answer."""
    if url:
        with _remote(url) as c:
            return _call_remote(getattr(c, op), req)
    from .routes import kinematics

    route = {"fk": kinematics.forward_kinematics, "ik": kinematics.inverse_kinematics}[op]
    return _local(route, req)


def _numbers(opt: str, text: str, n: int) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        fail(f"{opt} takes {n} comma-separated numbers, got {text!r}")
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        fail(f"{opt} takes {n} comma-separated finite numbers, got {text!r}")
    return vals


def _local(route: Any, req: Any) -> Any:
    from .convert import RequestError

    try:
        return route(req)
    except RequestError as e:
        fail(_first_error(e))


@cli.command()
def workspace(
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

    _finite("--range-deg", range_deg, positive=True)
    _finite("--yaw", yaw)
    _finite("--lift", lift)
    if not 2 <= n <= 1001:
        fail(f"--n must be between 2 and 1001, got {n}")
    marks = None if goal is None else tuple(math.radians(v) for v in _numbers("--goal", goal, 2))
    r = _load_robot(robot)
    legs = _support(support)
    try:
        stance = Stance.default(r, legs)
    except ValueError as e:
        fail(f"--support: {e}")
    a = np.radians(np.linspace(-range_deg, range_deg, n))
    ws = map_workspace(r, stance, GridSpec(np.radians([yaw]), a, a, dz=np.array([lift])))
    height = r.standing.body_height + lift
    title = (f"{r.name}, stance {','.join(stance.support)}, body height {height * 1e3:.0f} mm, "
             f"ψ = {yaw:g}°: {ws.feasible_fraction:.0%} feasible")  # fmt: skip
    out.write_bytes(workspace_slice_png(ws, title=title, goal=marks))  # type: ignore[arg-type]
    console.print(f"{ws.feasible_fraction:.1%} feasible; wrote {out}")
    counts = ws.failure_counts()
    if counts:
        table = Table("constraint", "cells failing")
        for k, v in sorted(counts.items(), key=lambda kv: -kv[1])[:12]:
            table.add_row(k, str(v))
        console.print(table)


@robots_cli.callback(invoke_without_command=True)
def robots(ctx: typer.Context) -> None:
    """List the robot presets."""
    if ctx.invoked_subcommand is not None:
        return
    from planners import PRESETS, get_preset

    table = Table("name", "description", "mass (kg)", "links l1/l2/l3 (mm)")
    for name in sorted(PRESETS):
        r = get_preset(name)
        table.add_row(name, r.description, f"{r.mass:.3g}",
                      "/".join(f"{v * 1000:.1f}" for v in r.link_lengths))  # fmt: skip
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
    header = (
        f"# hexapose robot description: {name}\n"
        "# Units: metres (lengths, positions), radians (joint ranges), kg, kg·m², rad/s, rad/s²,\n"
        "# rad/s³, N·m. Frames: body X right, Y forward, Z up; joint angles as in\n"
        "# docs/conventions.md.\n"
        "# Edit and load with --robot FILE (or send it as `robot` in an API request).\n"
    )  # fmt: skip
    body = yaml.safe_dump(get_preset(name).to_dict(), sort_keys=False, allow_unicode=True)
    path.write_text(header + body)
    console.print(f"wrote {path}")


# ---- report, figures, files ----------------------------------------------------------------

_UNITS = {
    "reachability": "", "joint_position": "rad", "joint_velocity": "rad/s",
    "joint_acceleration": "rad/s²", "joint_jerk": "rad/s³", "joint_torque": "N·m",
    "torque_speed": "N·m", "singularity": "", "stability": "m", "foot_drift": "m",
    "consistency": "rad/s or rad/s²",
}  # fmt: skip


def _goal_text(p: _Pose) -> str:
    s = f"ψ {p.yaw:g}°, θ {p.pitch:g}°, φ {p.roll:g}°"
    if p.dx or p.dy or p.lift:
        s += f", Δp ({p.dx:g}, {p.dy:g}, {p.lift:g}) m"
    return s


def _print_report(resp: m.PlanResponse) -> None:
    colour = "green" if resp.status == "ok" else "red"
    console.print(f"[bold]{resp.backend}[/bold]: [{colour}]{resp.status}[/{colour}] "
                  f"{resp.message}", soft_wrap=True)  # fmt: skip
    T = resp.details.get("T")
    if T is not None:
        binding = (resp.details.get("bounds") or {}).get("binding") or {}
        text = f"T = {T:.4f} s"
        if binding:
            text += f"; binding: {binding.get('limit')} {binding.get('joint') or ''}"
        console.print(text)
    if resp.report is None:
        return
    table = Table(Column("check", no_wrap=True), "status", Column("worst at", no_wrap=True),
                  "t (s)", "value", "limit", Column("unit", no_wrap=True), "ratio",
                  "failed samples")  # fmt: skip
    for c in resp.report.checks:
        w = c.worst
        st = {"passed": "[green]passed[/green]", "failed": "[red]failed[/red]"}.get(
            c.status, c.status
        )
        unit = _UNITS.get(c.name, "")
        if w is None:
            table.add_row(c.name, st, "", "", "", "", unit, "", "")
            continue

        def g(v: float | None) -> str:
            return "—" if v is None else f"{v:.4g}"

        table.add_row(c.name, st, w.joint or w.leg or "", f"{w.time:.3f}", g(w.value),
                      g(w.limit), unit, g(w.ratio), f"{c.n_failed}/{c.n_samples}")  # fmt: skip
    console.print(table, overflow="fold")
    console.print("ratio: share of the limit used (> 1 fails); torques quasi-static")


def _binding_mark(resp: m.PlanResponse) -> tuple[float, str] | None:
    T = resp.details.get("T")
    b = (resp.details.get("bounds") or {}).get("binding") or {}
    if T is not None and b.get("tau") is not None and b.get("joint"):
        return float(b["tau"]) * float(T), f"binding {b['limit']} of {b['joint']}"
    if resp.report is None:
        return None
    rated = [c for c in resp.report.checks if c.worst is not None and c.worst.ratio is not None
             and c.name in ("joint_velocity", "joint_acceleration", "joint_torque",
                            "torque_speed", "joint_jerk")]  # fmt: skip
    if not rated:
        return None
    c = max(rated, key=lambda c: c.worst.ratio or 0.0)  # type: ignore[union-attr]
    assert c.worst is not None
    return c.worst.time, f"highest {c.name} of {c.worst.joint}"


def _title(resp: m.PlanResponse, what: str) -> str:
    T = resp.details.get("T")
    t = f", T = {T:.4f} s" if isinstance(T, int | float) else ""
    return f"{resp.backend}: {what}{t}: {resp.status}"


def _figure_from_result(res: Any, problem: Any, what: str) -> Any:
    from planners.metrics import trajectory_torques
    from planners.plot import PlanFigure

    from .convert import plan_response

    traj = res.trajectory
    if traj is None:
        return None
    tau = trajectory_torques(problem.robot, problem.stance, traj)
    resp = plan_response(res, "none", problem)
    return PlanFigure(traj.t, traj.q, traj.qd, traj.qdd, tau, traj.support, problem.limits,
                      _title(resp, what), _binding_mark(resp),
                      resp.details.get("phase_plane"))  # fmt: skip


def _figure_from_response(resp: m.PlanResponse, robot: Robot, what: str) -> Any:
    import numpy as np

    from planners.limits import Limits
    from planners.plot import PlanFigure

    tr = resp.trajectory
    if tr is None or resp.ros is None:
        return None

    def arr(rows: list[list[float | None]]) -> np.ndarray:
        a = np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)
        return a.reshape(len(rows), -1, 3)

    support = tuple(dict.fromkeys(n.split(".")[0] for n in tr.joint_names))
    tau = arr([p.effort for p in resp.ros.points])
    return PlanFigure(np.array(tr.times), arr(tr.positions), arr(tr.velocities),
                      arr(tr.accelerations), tau, support, Limits.from_robot(robot),
                      _title(resp, what), _binding_mark(resp),
                      resp.details.get("phase_plane"))  # fmt: skip


def _write_outputs(
    resp: m.PlanResponse, data: Any, plot: Path | None, csv: Path | None, npz: Path | None
) -> None:
    if data is None:
        if plot is not None or csv is not None or npz is not None:
            why = resp.message or resp.status
            console.print(f"[yellow]nothing written:[/yellow] the {resp.backend} plan has no "
                          f"trajectory ({resp.status}: {why})", soft_wrap=True)  # fmt: skip
        return
    if plot is not None:
        from planners.plot import plan_png

        plot.write_bytes(plan_png(data))
        console.print(f"wrote {plot}")
    names = [f"{leg}.{j}" for leg in data.support for j in JOINT_NAMES]
    if csv is not None:
        import numpy as np

        n = len(data.t)
        cols = [data.t[:, None]] + [a.reshape(n, -1) for a in (data.q, data.qd, data.qdd)]
        kinds = ("position_rad", "velocity_rad_s", "acceleration_rad_s2")
        header = ["t_s"] + [f"{nm}.{kind}" for kind in kinds for nm in names]
        np.savetxt(csv, np.hstack(cols), delimiter=",", header=",".join(header), comments="",
                   fmt="%.10g")  # fmt: skip
        console.print(f"wrote {csv} ({n} samples; joints in columns, SI units)")
    if npz is not None:
        import numpy as np

        np.savez(npz, t=data.t, q=data.q, qd=data.qd, qdd=data.qdd, tau=data.tau,
                 support=np.array(data.support), joint_names=np.array(names))  # fmt: skip
        console.print(f"wrote {npz} (t (n,), q/qd/qdd/tau (n, legs, 3), SI units)")


def main() -> None:
    cli()


if __name__ == "__main__":
    main()
