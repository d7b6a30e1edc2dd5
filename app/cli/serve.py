"""``hexapose serve``: the HTTP service."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from .common import console, fail, first_error


def serve_cmd(
    host: Annotated[str | None, typer.Option(help="interface (default HEXAPOSE_HOST)")] = None,
    port: Annotated[int | None, typer.Option(help="TCP port (default HEXAPOSE_PORT)")] = None,
    workers: Annotated[int, typer.Option(help="uvicorn worker processes")] = 1,
    log_level: Annotated[str, typer.Option(help="uvicorn log level")] = "info",
) -> None:
    """Start the HTTP service (default robot phantomx; no configuration needed)."""
    import uvicorn

    from ..settings import Settings

    try:
        s = Settings()
    except ValueError as e:
        fail(f"settings: {first_error(e)}")
    if s.compute == "process" and workers == 1:  # the pool's forkserver, started early
        from .._lifecycle import start_forkserver

        start_forkserver()
    host, port = host or s.host, port or s.port
    options: dict[str, Any] = {"host": host, "port": port, "workers": workers}
    options.update(log_level=log_level, server_header=False)
    from .. import _listeners

    if workers > 1 and _listeners.supported(port):  # a listener per worker (app/_listeners.py)
        try:
            _listeners.run_workers(uvicorn.Config("app.main:app", **options))
        except OSError as e:
            fail(f"cannot listen on {host}:{port}: {e.strerror or e}", code=1)
        return
    uvicorn.run("app.main:app", **options)


def view_cmd(
    host: Annotated[str | None, typer.Option(help="interface (default HEXAPOSE_HOST)")] = None,
    port: Annotated[int | None, typer.Option(help="TCP port (default HEXAPOSE_PORT)")] = None,
    open_browser: Annotated[
        bool, typer.Option("--open/--no-open", help="open the page in the default browser")
    ] = False,
    log_level: Annotated[str, typer.Option(help="uvicorn log level")] = "warning",
) -> None:
    """Print (or open) the plan viewer's URL; start the service there first if nothing answers
    on it yet (then it runs until Ctrl-C)."""
    import webbrowser

    import httpx

    from ..settings import Settings

    try:
        s = Settings()
    except ValueError as e:
        fail(f"settings: {first_error(e)}")
    h, p = host or s.host, port or s.port
    page = f"http://{h}:{p}/viewer"
    try:
        running = httpx.get(f"http://{h}:{p}/healthz", timeout=1.0).status_code == 200
    except httpx.HTTPError:
        running = False
    console.print(page, highlight=False, soft_wrap=True)
    if open_browser:
        webbrowser.open(page)
    if not running:
        serve_cmd(host=h, port=p, workers=1, log_level=log_level)
