"""``hexapose serve``: the HTTP service."""

from __future__ import annotations

from typing import Annotated

import typer

from .common import fail, first_error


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
    uvicorn.run(
        "app.main:app",
        host=host or s.host,
        port=port or s.port,
        workers=workers,
        log_level=log_level,
        server_header=False,
    )
