"""A fresh service's first answers: ``hexapose serve`` started anew, then the time from its start
to its first answered plan, and each objective's first ``optimal`` request (every cache cold).

Run: ``python bench/bench_start.py [--starts 3]``. Per start: seconds from the process's start
to ``/healthz`` answering, to the first quintic plan answered (sent as soon as the port
accepts), and then the latency and status of the first request of each ``optimal`` objective
(default budget). The first row ("after install") starts with an empty numba cache
(``NUMBA_CACHE_DIR`` a new directory), as the first start after an install does: its
forkserver compiles the kernels before the service is ready; the others reuse that cache. The
smoke mode runs one start on numba's cache where it is, and asks for min_jerk and min_energy only.
Target (issue #22): first plan under 3 s; issue #20: every first ``optimal`` request ``ok``
within the default budget.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time

import _common
import httpx

GOAL = {"euler": [0.05, 0.1, -0.12]}
OBJECTIVES = [
    ("min_jerk", {"objective": "min_jerk"}),
    ("min_energy", {"objective": "min_energy"}),
    ("min_time", {"objective": "min_time"}),
    ("min_time path", {"objective": "min_time", "follow_path": True}),
]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def one_start(numba_cache: str | None) -> dict[str, float | str]:
    """One fresh ``hexapose serve``, with numba's cache in ``numba_cache`` (None: where it is)."""
    port = _port()
    url = f"http://127.0.0.1:{port}"
    t0 = time.monotonic()
    env = {**os.environ, "HEXAPOSE_PORT": str(port)}
    if numba_cache is not None:
        env["NUMBA_CACHE_DIR"] = numba_cache
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--log-level", "warning"], env=env
    )
    row: dict[str, float | str] = {}
    try:
        while True:
            try:
                r = httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}, timeout=30)
                break
            except httpx.TransportError:
                if proc.poll() is not None or time.monotonic() - t0 > 60:
                    raise RuntimeError("the service did not start") from None
                time.sleep(0.02)
        row["first plan s"] = time.monotonic() - t0
        row["first plan"] = r.json()["status"]
        for name, options in _common.sized(OBJECTIVES, OBJECTIVES[:2]):  # smoke: no min_time
            body = {"goal": GOAL, "backend": "optimal", "options": options, "output": "none"}
            t1 = time.monotonic()
            r = httpx.post(url + "/v1/plan", json=body, timeout=60)
            row[f"{name} s"] = time.monotonic() - t1
            row[name] = r.json().get("status", str(r.status_code))
    finally:
        proc.terminate()
        proc.wait(20)
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=3)
    args = ap.parse_args()
    if _common.SMOKE:  # one start on the cache as it is: the compile is the figures' business
        rows: list[dict[str, object]] = [{"start": 1, **one_start(None)}]
    else:
        with tempfile.TemporaryDirectory() as cache:
            rows = [{"start": "after install", **one_start(cache)}]
            rows += [{"start": k + 1, **one_start(cache)} for k in range(args.starts)]
    _common.report("start", rows)
    print("targets: first plan < 3 s (issue #22); every first optimal request ok (issue #20)")


if __name__ == "__main__":
    main()
