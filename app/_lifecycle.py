"""Worker processes die with their parent (Linux parent-death signal).

The service's pool starts a forkserver (a child of the server) which forks the workers. If the
server is killed with SIGKILL nothing tells them to stop; with ``PR_SET_PDEATHSIG`` the kernel
sends SIGKILL to each of them the moment its parent goes: the forkserver when the server dies
(this module is preloaded into it), each worker when the forkserver dies (:func:`die_with_parent`
is the pool's initializer). Elsewhere than Linux this is a no-op.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return  # not permitted here: the pool still shuts down cleanly on a normal exit
    if os.getppid() == 1:  # the parent died before the signal was armed
        os._exit(0)
