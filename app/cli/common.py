"""What every command shares: the error contract, option parsing, robots, the remote client.

Exit codes: 0 ok, 1 a plan that is not ok (infeasible, limits too tight, …), 2 bad input (one
line on stderr, ``error: --option: why (got value)``), 3 the service (``--url`` or
``HEXAPOSE_URL``) cannot be reached.
"""

from __future__ import annotations

import functools
import inspect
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
from rich.markup import escape

from planners import LEG_NAMES, Robot
from planners.planning import option_specs


class _Console(Console):
    def on_broken_pipe(self) -> None:
        """The reader left (``| head``): the rest goes nowhere and the command ends with its
        own exit code (rich's default exits 1, as if the plan had failed)."""
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def write_file(flag: str, path: Path, data: bytes | str) -> None:
    """Write a file the user named, a failure as the contract's one line."""
    try:
        if isinstance(data, str):
            path.write_text(data)
        else:
            path.write_bytes(data)
    except OSError as e:
        fail(f"{flag}: cannot write {path} ({e.strerror or e})")


def emit(text: str) -> None:
    """Raw text to stdout (JSON), a closed pipe handled as for the tables."""
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        console.on_broken_pipe()


# piped output (files, CI logs) gets a wide table rather than rich's 80-column default
console = _Console(width=None if sys.stdout.isatty() else 160)
err_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160)

UrlOpt = Annotated[
    str | None,
    typer.Option("--url", envvar="HEXAPOSE_URL", help="use a running service (else in-process)"),
]
BudgetOpt = Annotated[
    float | None,
    typer.Option(help="compute budget, seconds (default: the service's, 5 s)"),
]
EXIT_BAD_INPUT, EXIT_UNREACHABLE = 2, 3
RobotOpt = Annotated[str, typer.Option(help="preset name or a YAML/JSON robot file")]
SupportOpt = Annotated[str | None, typer.Option(help="support legs, e.g. RF,RR,LM (default all)")]
# the goal pose of every command that plans
YawOpt = Annotated[float, typer.Option(help="goal yaw ψ, degrees")]
PitchOpt = Annotated[float, typer.Option(help="goal pitch θ (about Y, sideways), degrees")]
RollOpt = Annotated[float, typer.Option(help="goal roll φ (about X, nose up/down), deg")]
LiftOpt = Annotated[float, typer.Option(help="body translation up, metres")]


def fail(msg: str, code: int = EXIT_BAD_INPUT) -> NoReturn:
    """One clear line on stderr (``error: …``), exit code 2 (bad input) or ``code``."""
    err_console.print(f"[red]error:[/red] {escape(msg)}", soft_wrap=True, highlight=False)
    raise typer.Exit(code)


def finite(name: str, v: float | None, *, positive: bool = False) -> None:
    if v is None:
        return
    if not math.isfinite(v):
        fail(f"{name}: must be a finite number (got {v})")
    if positive and v <= 0:
        fail(f"{name}: must be > 0 (got {v:g})")


def support_legs(support: str | None) -> list[str] | None:
    if support is None:
        return None
    legs = [s.strip().upper() for s in support.split(",") if s.strip()]
    bad = [leg for leg in legs if leg not in LEG_NAMES]
    if bad:
        fail(f"--support: unknown legs {bad}; legs are {','.join(LEG_NAMES)}")
    if len(legs) < 3 or len(set(legs)) != len(legs):
        fail(f"--support: needs at least 3 distinct legs (got {support!r})")
    return legs


def load_robot(ref: str) -> Robot:
    from pydantic import ValidationError

    from planners import PRESETS, get_preset

    p = Path(ref)
    if ref in PRESETS:
        return get_preset(ref)
    if p.suffix.lower() not in (".yaml", ".yml", ".json"):
        fail(
            f"--robot: {ref!r} is neither a preset ({', '.join(sorted(PRESETS))}) nor a "
            ".yaml/.yml/.json file"
        )
    if not p.is_file():
        fail(f"--robot: no such file (got {ref!r})")
    try:
        return Robot.load(p)
    except ValidationError as e:
        errs = e.errors()
        where = ".".join(str(x) for x in errs[0]["loc"]) or "(top level)"
        more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
        fail(f"--robot: {ref}: {where}: {errs[0]['msg']}{more}")
    except (OSError, ValueError) as e:  # unreadable, or not YAML/JSON
        fail(f"--robot: {ref}: {e}")


def robot_ref(ref: str) -> str | dict[str, Any]:
    from planners import PRESETS

    if ref in PRESETS:
        return ref
    data: dict[str, Any] = json.loads(load_robot(ref).model_dump_json())
    return data


def numbers(opt: str, text: str, n: int) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        fail(f"{opt}: takes {n} comma-separated numbers (got {text!r})")
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        fail(f"{opt}: takes {n} comma-separated finite numbers (got {text!r})")
    return vals


def leg_name(name: str) -> str:
    leg = name.upper()
    if leg not in LEG_NAMES:
        fail(f"--leg: unknown leg {name!r}; legs are {','.join(LEG_NAMES)}")
    return leg


# request fields → the flag that sets them (loc prefixes; the back-ends' options by name)
FLAGS: dict[tuple[str, ...], str] = {
    ("backend",): "--backend",
    ("backends",): "--backends",
    ("robot",): "--robot",
    ("stance",): "--support",
    ("options", "dt"): "--dt",
    ("options", "n_points"): "--n-points",
    ("options", "on_infeasible"): "--on-infeasible",
    ("options", "duration"): "--duration",
    ("options", "path"): "--path",
    ("options", "budget_s"): "--budget",
    ("options", "min_duration"): "--duration",
    ("budget_s",): "--budget",
    ("dt",): "--dt",
    ("duration",): "--duration",
    ("path",): "--path",
    ("min_duration",): "--duration",
    ("pose", "euler"): "--euler",
    ("pose", "position"): "--position",
    ("foot",): "--foot",
    ("body_link",): "--body-link",
    ("name",): "--name",
    ("urdf",): "URDF",
}


def flag_of(loc: list[str]) -> str:
    """The CLI flag that sets the request field ``loc``, else the field's dotted name."""
    if loc and loc[-1] in option_specs() and (len(loc) == 1 or loc[:-1] == ["options"]):
        return option_flag(loc[-1])
    for k in range(len(loc), 0, -1):
        if tuple(loc[:k]) in FLAGS:
            return FLAGS[tuple(loc[:k])]
    return ".".join(loc)


def first_error(e: Exception) -> str:
    """The first validation error as ``--flag: why (got value)``, naming the flag that sets the
    field where one does."""
    errors = getattr(e, "errors", None)
    if callable(errors):
        errors = errors()
    if isinstance(errors, list) and errors:
        first = errors[0]
        loc = [str(x) for x in first.get("loc", []) if x != "body"]
        got = first.get("input")
        msg = str(first.get("msg"))
        return f"{flag_of(loc)}: {msg}" + (f" (got {got!r})" if got is not None else "")
    return str(e)


def remote(url: str) -> Any:
    from hexapose_client import Client

    return Client(url, api_key=os.environ.get("HEXAPOSE_API_KEY") or None)


def call_remote(fn: Any, *args: Any) -> Any:
    from hexapose_client import APIConnectionError, APIStatusError, UnprocessableEntityError

    try:
        return fn(*args)
    except UnprocessableEntityError as e:
        fail(f"{e.field}: {e.errors[0].get('msg') if e.errors else e}")
    except APIStatusError as e:
        fail(f"the service answered {e.status_code}: {e}")
    except APIConnectionError as e:
        fail(f"--url: cannot reach the service ({e})", EXIT_UNREACHABLE)


def through(op: str, req: Any, url: str | None) -> Any:
    """The service layer's ``op`` (a function of the request alone) through a running service
    (``url``, by the SDK's method of the same name) or in-process, with the same answer."""
    if url:
        with remote(url) as c:
            return call_remote(getattr(c, op), req)
    from .. import service

    return local(getattr(service, op), req)


def local(fn: Any, *args: Any) -> Any:
    """A service-layer call in-process, its request errors as the one-line contract."""
    from ..convert import RequestError

    try:
        return fn(*args)
    except RequestError as e:
        fail(first_error(e))


@dataclass(frozen=True)
class Goal:
    """The goal pose as the CLI takes it: angles in degrees, translations in metres."""

    yaw: float
    pitch: float
    roll: float
    dx: float = 0.0
    dy: float = 0.0
    lift: float = 0.0

    def check(self) -> None:
        for name in ("yaw", "pitch", "roll", "dx", "dy", "lift"):
            finite(f"--{name}", getattr(self, name))

    def pose(self, robot: Robot) -> m.Pose:
        p = robot.default_body_position + [self.dx, self.dy, self.lift]
        euler = [math.radians(a) for a in (self.yaw, self.pitch, self.roll)]
        return m.Pose(euler=euler, position=[float(v) for v in p])

    def text(self) -> str:
        s = f"ψ {self.yaw:g}°, θ {self.pitch:g}°, φ {self.roll:g}°"
        if self.dx or self.dy or self.lift:
            s += f", Δp ({self.dx:g}, {self.dy:g}, {self.lift:g}) m"
        return s


def option_flag(name: str) -> str:
    """The CLI flag of a back-end option: ``nodes`` → ``--nodes``, ``follow_path`` →
    ``--follow-path``."""
    return "--" + name.replace("_", "-").lower()


def backend_option_parameters() -> list[inspect.Parameter]:
    """One CLI option per option a registered back-end declares (its flag ``--name``, its help,
    default and kind), derived from the declarations as the API's schema is."""
    out = []
    for name, (spec, _) in option_specs().items():
        flag = option_flag(name)
        base: Any = {"float": float, "int": int, "bool": bool, "choice": str}[spec.kind]
        help_text = spec.help + (f" [{'|'.join(spec.choices)}]" if spec.choices else "")
        if spec.kind == "bool":
            opt = typer.Option(f"{flag}/--no-{flag[2:]}", help=help_text)
        else:
            opt = typer.Option(flag, help=help_text)
        ann = base | None if spec.nullable else base
        out.append(
            inspect.Parameter(
                name,
                inspect.Parameter.KEYWORD_ONLY,
                default=spec.default,
                annotation=Annotated[ann, opt],
            )
        )
    return out


def with_backend_options(fn: Any) -> Any:
    """A command calling ``fn(**kw)`` with its declared parameters plus every back-end option
    registered now (keyword only), for typer to read."""

    @functools.wraps(fn)
    def command(**kw: Any) -> Any:
        return fn(**kw)

    sig = inspect.signature(fn, eval_str=True)
    params = [p for p in sig.parameters.values() if p.kind != inspect.Parameter.VAR_KEYWORD]
    command.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[*params, *backend_option_parameters()]
    )
    return command


def backend_values(kw: dict[str, Any]) -> dict[str, Any]:
    """The back-end options among a command's keyword arguments."""
    specs = option_specs()
    return {k: v for k, v in kw.items() if k in specs}
