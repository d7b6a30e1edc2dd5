"""A fresh service's first answers: ``hexapose serve`` started anew, then the time from its start
to its first answered plan, and each objective's first ``optimal`` request (every cache cold).

Run: ``python bench/bench_start.py [--starts 3]``. Per start: seconds from the process's start
to ``/healthz`` answering, to the first quintic plan answered (sent as soon as the port
accepts), and then the latency and status of the first request of each ``optimal`` objective
(default budget), and (``compiles done s``) when the warm-up's structures are built and their
node code compiled in the background (``compiled``) or loaded from the on-disk cache
(``loaded``). The first row ("after install") starts with an empty numba cache
(``NUMBA_CACHE_DIR`` a new directory) and an empty compiled-code cache
(``HEXAPOSE_CODEGEN_DIR``), as the first start after an install does: its forkserver compiles
the kernels before the service is ready, its heavy worker the node code behind it; the others
reuse both caches. The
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
from pathlib import Path

import _common
import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from live import metric  # tests/ first

GOAL = {"euler": [0.05, 0.1, -0.12]}
COMPILE_WAIT_S = 900.0  # the longest wait for the first start's compiles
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


def _compiles_done(url: str, t0: float) -> dict[str, float]:
    """Wait for the warm-up's structures and their compiled code: a cheap heavy request each
    second refreshes the heavy worker's gauges (they are its last job's). Returns the seconds
    from the start and the functions compiled and loaded."""
    body = {"goal": GOAL, "backend": "optimal", "output": "none"}
    while time.monotonic() - t0 < COMPILE_WAIT_S:
        httpx.post(url + "/v1/plan", json=body, timeout=60)
        m = httpx.get(url + "/metrics").text
        built = metric(m, "hexapose_nlp_cache_entries") >= 8  # the warm-up's structures
        if built and metric(m, "hexapose_codegen_pending") == 0:
            return {
                "compiles done s": time.monotonic() - t0,
                "compiled": metric(m, "hexapose_codegen_compiled"),
                "loaded": metric(m, "hexapose_codegen_loaded"),
            }
        time.sleep(1.0)
    return {"compiles done s": float("nan")}


def one_start(numba_cache: str | None, code_dir: str | None = None) -> dict[str, float | str]:
    """One fresh ``hexapose serve``, with numba's cache in ``numba_cache`` and the compiled node
    code's in ``code_dir`` (None: where they are)."""
    port = _port()
    url = f"http://127.0.0.1:{port}"
    t0 = time.monotonic()
    env = {**os.environ, "HEXAPOSE_PORT": str(port)}
    if numba_cache is not None:
        env["NUMBA_CACHE_DIR"] = numba_cache
    if code_dir is not None:
        env["HEXAPOSE_CODEGEN_DIR"] = code_dir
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
        if not _common.SMOKE:
            row.update(_compiles_done(url, t0))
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
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as code:
            rows = [{"start": "after install", **one_start(cache, code)}]
            rows += [{"start": k + 1, **one_start(cache, code)} for k in range(args.starts)]
    _common.report("start", rows)
    print("targets: first plan < 3 s (issue #22); every first optimal request ok (issue #20)")


if __name__ == "__main__":
    main()
