"""``hexapose serve --workers N`` on Linux: each of uvicorn's worker processes listens on a
socket of its own, bound with ``SO_REUSEPORT``, so that the kernel spreads new connections over
the workers by a hash of their addresses.

uvicorn's default binds one socket in its supervisor and shares it with the workers: a burst of
connections (a client's pool opening at once) goes to the worker that wakes first, which accepts
them all and serves every request on them while the others idle, with their compute pools
(wrk's 16 connections, opened at once as ``bench/bench_api.py`` opens them, were once all on one
of two workers). Elsewhere, and
for port 0 (each worker would get a port of its own), uvicorn's shared socket is kept.

uvicorn's supervisor (restarts, signals, health checks) is used as it is: it spawns each worker
with the list of sockets it is given, pickled; the list here holds a :class:`ReusePortListener`,
which unpickles in the worker as a socket bound there.
"""

from __future__ import annotations

import socket
import sys
from typing import Any, cast


def supported(port: int) -> bool:
    return sys.platform.startswith("linux") and hasattr(socket, "SO_REUSEPORT") and port != 0


def bind_reuse_port(
    host: str, port: int, backlog: int, *, reuse_port: bool = True
) -> socket.socket:
    """A TCP socket listening on ``host:port``, in a ``SO_REUSEPORT`` group unless
    ``reuse_port`` is False. Raises OSError where the address cannot be bound."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if reuse_port:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        sock.bind((host, port))
        sock.listen(backlog)
    except OSError:
        sock.close()
        raise
    return sock


class ReusePortListener:
    """Stands in for a socket in uvicorn's list of listeners; each worker process that
    unpickles it gets a socket of its own (:func:`bind_reuse_port`)."""

    def __init__(self, host: str, port: int, backlog: int) -> None:
        self.host, self.port, self.backlog = host, port, backlog

    def __reduce__(self) -> tuple[Any, tuple[str, int, int]]:
        return bind_reuse_port, (self.host, self.port, self.backlog)


def run_workers(config: Any) -> None:
    """uvicorn's supervisor over ``config.workers`` processes (``config``: a ``uvicorn.Config``
    of a TCP host and port), each on its own listener. Raises OSError at once where the
    address cannot be bound, before any worker starts."""
    from uvicorn.supervisors import Multiprocess

    # a port in use, by anyone (another server's group too, which a SO_REUSEPORT bind would
    # join, sharing its traffic): said here, once, as uvicorn's own bind says it
    bind_reuse_port(config.host, config.port, 1, reuse_port=False).close()
    listener = ReusePortListener(config.host, config.port, config.backlog)
    Multiprocess(config, sockets=[cast(socket.socket, listener)]).run()
