"""The ``hexapose`` command line, one module per command group; degrees at this edge only.

Every command runs in-process through the service layer (:mod:`app.service`) by default; with
``--url`` (or ``HEXAPOSE_URL``) it asks a running service through the SDK instead, and prints
the same. Exit codes: 0 ok, 1 a plan that is not ok (infeasible, limits too tight, …), 2 bad
input (one line on stderr naming the option). The back-ends' own options become flags of
``plan`` and ``compare`` when the command line is built (:func:`build_cli`).
"""

from __future__ import annotations

import typer

from .kinematics import fk_cmd, ik_cmd
from .plan import compare_cmd, plan_cmd
from .robots import robots_cli
from .serve import serve_cmd
from .workspace import workspace_cmd


def build_cli() -> typer.Typer:
    """The command line for the back-ends registered now."""
    from .common import with_backend_options

    cli = typer.Typer(
        help="hexapose: steady posture transitions for hexapods",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
    )
    cli.command("serve")(serve_cmd)
    cli.command("plan")(with_backend_options(plan_cmd))
    cli.command("compare")(with_backend_options(compare_cmd))
    cli.command("fk")(fk_cmd)
    cli.command("ik")(ik_cmd)
    cli.command("workspace")(workspace_cmd)
    cli.add_typer(robots_cli, name="robots")
    return cli


cli = build_cli()


def main() -> None:
    cli()


__all__ = ["build_cli", "cli", "main"]
