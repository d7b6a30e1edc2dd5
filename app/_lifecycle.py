"""The workers' forkserver (its context, its early start), and worker processes that die with
their parent (Linux parent-death signal). Light imports only: ``hexapose serve`` starts the
forkserver from here before anything heavy is loaded.

The service's pool starts a forkserver (a child of the server) which forks the workers. If the
server is killed with SIGKILL nothing tells them to stop; with ``PR_SET_PDEATHSIG`` the kernel
sends SIGKILL to each of them the moment its parent goes: the forkserver when the server dies
(this module is preloaded into it), each worker when the forkserver dies (:func:`die_with_parent`
is the pool's initializer). Elsewhere than Linux this is a no-op.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from typing import Any

PR_SET_PDEATHSIG = 1
FORKSERVER_PRELOAD = ["app._forkserver", "app.jobs"]
DEFAULT_COMPUTE = "process"  # Settings.compute's default (a test holds them equal)


def forkserver_context() -> Any:
    """The workers' multiprocessing context: a forkserver that has imported the jobs (so every
    worker starts with the core loaded)."""
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(FORKSERVER_PRELOAD)
    return ctx


def start_forkserver() -> None:
    """Start the workers' forkserver now: ``hexapose serve`` calls it before it imports the
    service, so that the forkserver's imports (the core, its back-ends) run beside the
    server's own (FastAPI, the API models) on another core instead of after them."""
    forkserver_context()
    from multiprocessing import forkserver

    forkserver.ensure_running()


def compute_from_environment() -> str:
    """``HEXAPOSE_COMPUTE`` as pydantic-settings reads it (names case-insensitive), without
    loading pydantic: ``hexapose serve`` starts the forkserver before the settings are parsed.
    A wrong value starts none here and is reported by ``serve``."""
    names = {k.upper(): v for k, v in os.environ.items()}
    return names.get("HEXAPOSE_COMPUTE", DEFAULT_COMPUTE)


def die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return  # not permitted here: the pool still shuts down cleanly on a normal exit
    if os.getppid() == 1:  # the parent died before the signal was armed
        os._exit(0)
