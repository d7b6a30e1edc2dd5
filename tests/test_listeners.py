"""``hexapose serve --workers N``: each worker listens on its own SO_REUSEPORT socket
(app/_listeners.py), so that a burst of connections is spread over the workers instead of
going to whichever wakes first."""

from __future__ import annotations

import os
import pickle
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from live import descendants, free_port, live_server_proc

from app import _listeners

ROOT = Path(__file__).resolve().parents[1]


def _established(pid: int, port: int) -> int:
    """TCP connections to local ``port`` in ESTABLISHED state held by process ``pid``."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    count = 0
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for row in Path(table).read_text().splitlines()[1:]:
            f = row.split()
            local_port, state, inode = int(f[1].rsplit(":", 1)[1], 16), f[3], f[9]
            count += local_port == port and state == "01" and inode in inodes
    return count


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="SO_REUSEPORT balancing")
def test_a_burst_of_connections_is_spread_over_the_workers() -> None:
    """16 connections opened at once (as wrk or a client's pool opens them), each with a
    request answered on it: both workers hold some (uvicorn's shared socket gave one worker
    all 16; by the kernel's hash, all 16 on one of two sockets has odds of 2⁻¹⁵)."""
    env = {"HEXAPOSE_COMPUTE": "thread"}  # no pools: the workers themselves
    with live_server_proc(env, workers=2) as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        conns = [socket.create_connection(("127.0.0.1", port)) for _ in range(16)]
        try:
            for c in conns:
                c.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
            for c in conns:
                assert c.recv(65536).startswith(b"HTTP/1.1 200")
            workers = [p for p in descendants(proc.pid) if _serves(p)]
            held = sorted(_established(p, port) for p in workers)
            assert len(held) == 2 and sum(held) == 16, held
            assert held[0] >= 1, held
        finally:
            for c in conns:
                c.close()


def _serves(pid: int) -> bool:
    """A uvicorn worker: spawned by the supervisor (not its forkserver or resource tracker)."""
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"multiprocessing.spawn" in cmd


def test_a_port_in_use_fails_at_once_with_one_clear_line() -> None:
    """Any listener on the port (a plain one, or another server's SO_REUSEPORT group, which
    a SO_REUSEPORT bind would silently join) stops ``serve --workers 2`` before a worker
    starts: exit code 1 and ``error: cannot listen on …``."""
    for reuse_port in (False, True):
        port = free_port()
        taken = _listeners.bind_reuse_port("127.0.0.1", port, 8, reuse_port=reuse_port)
        try:
            out = subprocess.run(
                [sys.executable, "-m", "app", "serve", "--workers", "2"],
                env={**os.environ, "HEXAPOSE_PORT": str(port), "HEXAPOSE_HOST": "127.0.0.1"},
                cwd=ROOT,
                capture_output=True,
                text=True,
                timeout=60,
            )
        finally:
            taken.close()
        assert out.returncode == 1, (out.returncode, out.stderr)
        assert f"error: cannot listen on 127.0.0.1:{port}: Address already in use" in out.stderr


def test_the_listener_unpickles_as_a_socket_of_its_own() -> None:
    """What each spawned worker receives: a listening socket bound in its own process, in
    one SO_REUSEPORT group with its siblings."""
    port = free_port()
    placeholder = _listeners.ReusePortListener("127.0.0.1", port, 16)
    a, b = pickle.loads(pickle.dumps(placeholder)), pickle.loads(pickle.dumps(placeholder))
    try:
        assert isinstance(a, socket.socket) and a.fileno() != b.fileno()
        assert a.getsockname() == b.getsockname() == ("127.0.0.1", port)
        assert a.getsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT) == 1
        with socket.create_connection(("127.0.0.1", port)):
            pass
    finally:
        a.close()
        b.close()
    assert _listeners.supported(port) == sys.platform.startswith("linux")
    assert not _listeners.supported(0)  # port 0: each worker would get a port of its own
