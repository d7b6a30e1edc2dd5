"""Fault behaviour of the service on loopback (bounded in time and count; nothing leaves the
machine). Run: ``python bench/bench_faults.py``.

Rows: peak server memory (server + forkserver + workers, RSS) with 24 clients that send a plan
with a ~17 MB answer and never read it; small-plan latency while 10 abandoned heavy compares
are in the system; recovery time after ``kill -9`` of a worker and of the forkserver; processes
left after ``kill -9`` of the server; plan throughput and latency at 100 requests/s (the paced
client of bench_api.py).
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import sys
import time
from pathlib import Path

import _common
import httpx

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))
from bench_api import paced  # noqa: E402
from live import descendants, live_server_proc, raw_post, running  # noqa: E402

GOAL = {"euler": [0.05, 0.07, -0.1]}
SMALL = {"goal": GOAL, "output": "none"}


def rss_mb(pids: set[int]) -> float:
    total = 0
    for p in pids:
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            pass
    return total / 1024


def plan_ok(url: str, timeout: float = 30) -> float:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            if httpx.post(url + "/v1/plan", json=SMALL, timeout=30).status_code == 200:
                return time.monotonic() - t0
        except httpx.HTTPError:
            pass
        time.sleep(0.05)
    return float("nan")


def main() -> None:
    rows = []
    with live_server_proc() as (url, proc):
        port = int(url.rsplit(":", 1)[1])
        plan_ok(url)
        base = rss_mb({proc.pid} | descendants(proc.pid))
        big = json.dumps({"goal": GOAL, "options": {"min_duration": 2.0, "dt": 0.0002}}).encode()
        socks = [raw_post(port, big) for _ in range(24)]
        peak, t0 = base, time.monotonic()
        while time.monotonic() - t0 < _common.sized(15, 1):
            peak = max(peak, rss_mb({proc.pid} | descendants(proc.pid)))
            time.sleep(0.2)
        refused = sum(
            1 for _ in range(5) if httpx.post(url + "/v1/plan", json=SMALL).status_code == 503
        )
        for s in socks:
            s.close()
        note = f"baseline {base:.0f} MB; {refused}/5 new plans got 503 meanwhile"
        rows.append(
            {
                "what": "24 clients that never read a ~17 MB answer",
                "value": round(peak - base, 1),
                "unit": "MB over baseline",
                "note": note,
            }
        )

        plan_ok(url)
        heavy = json.dumps(
            {
                "goal": GOAL,
                "backends": ["quintic"] * 3,
                "output": "none",
                "options": {"t_search": "iterative", "iterative_step": 0.0001, "budget_s": 3.0},
            }
        ).encode()
        socks = [raw_post(port, heavy, "/v1/plan/compare") for _ in range(10)]
        time.sleep(0.3)
        for s in socks:
            s.close()
        t0 = time.monotonic()
        r = httpx.post(url + "/v1/plan", json=SMALL, timeout=60)
        rows.append(
            {
                "what": "small plan after 10 abandoned heavy compares (budget 3 s)",
                "value": round(time.monotonic() - t0, 2),
                "unit": "s",
                "note": f"status {r.status_code}",
            }
        )

        for victim in ("worker", "forkserver"):
            plan_ok(url)
            forks = [
                p
                for p in descendants(proc.pid)
                if b"forkserver" in Path(f"/proc/{p}/cmdline").read_bytes()
            ]
            targets = forks if victim == "forkserver" else sorted(descendants(forks[0]))[:1]
            for p in targets:
                os.kill(p, signal.SIGKILL)
            rows.append(
                {
                    "what": f"recovery after kill -9 of the {victim}",
                    "value": round(plan_ok(url), 2),
                    "unit": "s",
                    "note": "until a plan answers 200 again (503 before)",
                }
            )

        plan_ok(url)
        paced_s = _common.sized(5.0, 1.0)
        res = asyncio.run(paced(url, 100.0, paced_s))
        rows.append(
            {
                "what": f"plans at 100 requests/s for {paced_s:g} s",
                "value": round(res["p99 ms"], 1),
                "unit": "ms p99",
                "note": f"p50 {res['p50 ms']:.1f} ms, "
                f"{res['req/s (2xx)']:.0f} 2xx/s, {res['non-2xx']} non-2xx",
            }
        )

        kids = descendants(proc.pid)
        proc.kill()
        proc.wait(10)
        left_s = _common.sized(3.0, 1.0)
        time.sleep(left_s)
        rows.append(
            {
                "what": f"processes left {left_s:g} s after kill -9 of the server",
                "value": len(running(kids)),
                "unit": "processes",
                "note": f"of {len(kids)} descendants",
            }
        )
    _common.report("faults", rows)


if __name__ == "__main__":
    main()
