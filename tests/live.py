"""A real service (``hexapose serve``, uvicorn) on loopback, started by tests."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def live_server(env: dict[str, str] | None = None, workers: int = 1) -> Iterator[str]:
    with live_server_proc(env, workers) as (url, _):
        yield url


@contextmanager
def live_server_proc(
    env: dict[str, str] | None = None, workers: int = 1
) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """``hexapose serve`` (as users start it: its workers' forkserver starts first, beside the
    service's own imports) on a free loopback port."""
    port = free_port()
    cmd = [sys.executable, "-m", "app", "serve", "--log-level", "warning"]
    if workers != 1:  # uvicorn's own worker processes, each with its pool
        cmd += ["--workers", str(workers)]
    proc = subprocess.Popen(cmd, env={**os.environ, "HEXAPOSE_PORT": str(port), **(env or {})})
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the service did not start (exit code {proc.poll()})")
            time.sleep(0.1)
        yield url, proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


def descendants(pid: int) -> set[int]:
    """Every descendant process of ``pid`` (Linux /proc)."""
    kids: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        kids.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = set(), [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.add(k)
            todo.append(k)
    return out


def cpu_seconds(pids: set[int]) -> float:
    """User plus system CPU seconds used so far by those of ``pids`` still there."""
    tick, total = os.sysconf("SC_CLK_TCK"), 0
    for p in pids:
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])
    return total / tick


def settled(pid: int, idle: float = 0.05, window: float = 0.5, timeout: float = 60.0) -> float:
    """Wait until ``pid`` and its descendants use under ``idle`` of a core over ``window``
    seconds (a fresh server's warm-up done); returns the seconds waited."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        pids = {pid} | descendants(pid)
        c0 = cpu_seconds(pids)
        time.sleep(window)
        if cpu_seconds(pids) - c0 < idle * window:
            break
    return time.monotonic() - t0


def running(pids: set[int]) -> set[int]:
    """Those of ``pids`` that still run (not gone, not zombies)."""
    alive = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(p)
    return alive


def raw_post(port: int, body: bytes, path: str = "/v1/plan") -> socket.socket:
    """Send a request on a raw socket with a tiny receive buffer and never read the answer (a
    slow reader)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    head = (
        f"POST {path} HTTP/1.1\r\nhost: x\r\ncontent-type: application/json\r\n"
        f"content-length: {len(body)}\r\n\r\n"
    ).encode()
    s.sendall(head + body)
    return s


def metric(text: str, name: str, *, required: bool = False) -> float:
    """A gauge or counter of ``/metrics`` text summed over its labels (workers); 0.0 where it has
    no sample yet, unless ``required``."""
    vals = [float(x.rsplit(" ", 1)[1]) for x in text.splitlines() if x.startswith(name + "{")]
    assert vals or not required, f"{name} not in /metrics"
    return sum(vals)
