"""The ``hexapose`` command's entry point (``python -m app`` too).

For ``hexapose serve`` it starts the service's worker forkserver first, before the command
line, the settings (pydantic) and the service are imported: the forkserver's own imports (the
core and the light back-ends, :mod:`app._forkserver`) then run on the other core beside this
process's, and the service's first answer comes about a second sooner
(``bench/bench_start.py``). Everything else goes straight to :func:`app.cli.main`.
"""

from __future__ import annotations

import sys


def main() -> None:
    argv = sys.argv[1:]
    if argv[:1] == ["serve"] and not any(a.startswith("--workers") for a in argv):
        _start_forkserver()
    from .cli import main as cli_main

    cli_main()


def _start_forkserver() -> None:
    from ._lifecycle import compute_from_environment, start_forkserver

    if compute_from_environment() == "process":
        start_forkserver()
