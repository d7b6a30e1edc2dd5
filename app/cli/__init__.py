"""The ``hexapose`` command line, one module per command group; degrees at this edge only.

Every command runs in-process through the service layer (:mod:`app.service`) by default; with
``--url`` (or ``HEXAPOSE_URL``) it asks a running service through the SDK instead, and prints
the same. Exit codes: 0 ok, 1 a plan that is not ok (infeasible, limits too tight, …), 2 bad
input (one line on stderr naming the option). The back-ends' own options become flags of
``plan`` and ``compare`` when the command line is built (:func:`build_cli`).
"""

from __future__ import annotations

import os
import sys
from typing import Any, NoReturn

import typer
from rich.markup import escape
from typer.core import TyperGroup

from .common import EXIT_BAD_INPUT, err_console

try:  # typer vendors click from 0.2x on; its exceptions are not the click package's
    from typer._click import exceptions as click
except ImportError:  # pragma: no cover - an older typer on the click package
    import click.exceptions as click  # type: ignore[no-redef]
from .kinematics import fk_cmd, ik_cmd
from .plan import compare_cmd, plan_cmd
from .robots import robots_cli
from .serve import serve_cmd, view_cmd
from .simulate import simulate_cmd
from .sweep import sweep_cmd
from .workspace import ranges_cmd, workspace_cmd


class ContractGroup(TyperGroup):
    """The command group that keeps the CLI's contract for click's own errors too: one line
    ``error: --option: why (got value)`` and exit code 2; a closed pipe (``| head``) is not a
    failure (exit 0)."""

    def main(self, *args: Any, **kwargs: Any) -> Any:
        kwargs["standalone_mode"] = False
        given = kwargs.get("args", args[0] if args else None)
        argv = list(given) if given is not None else sys.argv[1:]
        try:
            rv = super().main(*args, **kwargs)
        except typer.Exit as e:
            sys.exit(e.exit_code)
        except click.NoArgsIsHelpError as e:
            e.show()
            sys.exit(0)
        except click.UsageError as e:
            _usage_error(e, argv)
        except click.ClickException as e:
            err_console.print(f"[red]error:[/red] {escape(e.format_message())}", highlight=False)
            sys.exit(e.exit_code)
        except typer.Abort:
            sys.exit(130)
        except BrokenPipeError:
            _quiet_stdout()
            sys.exit(0)
        sys.exit(rv if isinstance(rv, int) else 0)


def _quiet_stdout() -> None:
    """The reader left (``| head``): send what is still buffered nowhere."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _usage_error(e: click.UsageError, argv: list[str]) -> NoReturn:
    """click's usage errors in the contract's one line, naming the option and the value."""
    opt, why, got = "", e.format_message(), None
    if isinstance(e, click.MissingParameter) and e.param is not None:
        opt, why = (e.param.opts or [e.param.name or ""])[0], "missing (it has no default)"
    elif isinstance(e, click.BadParameter) and e.param is not None:
        opt = (e.param.opts or [e.param.name or ""])[0]
        why = e.message
        if opt in argv and argv.index(opt) + 1 < len(argv):
            got = argv[argv.index(opt) + 1]
    elif isinstance(e, click.NoSuchOption):
        opt, why = (
            e.option_name,
            "no such option"
            + (f"; did you mean {', '.join(e.possibilities)}?" if e.possibilities else ""),
        )
    elif "unexpected extra argument" in why.lower():
        extra = why.rsplit("(", 1)[-1].rstrip(")").split()
        k = argv.index(extra[0]) if extra and extra[0] in argv else -1
        if k > 0 and argv[k - 1].startswith("--"):
            opt, why, got = argv[k - 1], "is a flag and takes no value", extra[0]
    line = f"{opt}: {why}" if opt else why
    if got is not None:
        line += f" (got {got!r})"
    err_console.print(f"[red]error:[/red] {escape(line)}", soft_wrap=True, highlight=False)
    sys.exit(EXIT_BAD_INPUT)


def build_cli() -> typer.Typer:
    """The command line for the back-ends registered now."""
    from .common import with_backend_options

    cli = typer.Typer(
        cls=ContractGroup,
        help="hexapose: steady posture transitions for hexapods",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )
    cli.command("serve")(serve_cmd)
    cli.command("view")(view_cmd)
    cli.command("simulate")(simulate_cmd)
    cli.command("plan")(with_backend_options(plan_cmd))
    cli.command("compare")(with_backend_options(compare_cmd))
    cli.command("fk")(fk_cmd)
    cli.command("ik")(ik_cmd)
    cli.command("workspace")(workspace_cmd)
    cli.command("ranges")(ranges_cmd)
    cli.command("sweep")(sweep_cmd)
    cli.add_typer(robots_cli, name="robots")
    return cli


cli = build_cli()


def main() -> None:
    cli()


__all__ = ["build_cli", "cli", "main"]
