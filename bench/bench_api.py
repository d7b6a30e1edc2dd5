"""Requests/s and latency of POST /v1/plan (quintic) against a local uvicorn on loopback.

Run: ``python bench/bench_api.py [--workers 1 2] [--seconds 10]``. Needs ``wrk`` (Debian
package) for the saturation run. Targets: issue 5's ≥ 300 requests/s and p99 ≤ 50 ms at
100 requests/s; issue 22's, with two workers, ≥ 400 plans/s and p99 ≤ 30 ms.

Each server is measured once its start has settled (its processes under 5 % of a core: the
heavy workers' NLP builds done), as a service runs, and the wait is reported (``warm-up s``).

- saturation: ``wrk -t1 -c16`` for a fixed time, goals varied per request (nothing cached);
- paced: a minimal asyncio HTTP/1.1 client on keep-alive connections sends 100 requests/s for a
  fixed time and measures each latency (httpx's own overhead would dominate the figures).

The load generators run on the same 2-core machine and take CPU from the server.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import _common

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
from live import live_server, live_server_proc, settled  # noqa: E402, F401  (tests/ first)


def _ms(text: str) -> float:
    value, unit = re.fullmatch(r"([\d.]+)(us|ms|s)", text).groups()  # type: ignore[union-attr]
    return float(value) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def saturate(url: str, seconds: float, connections: int) -> dict[str, object]:
    cmd = [
        "wrk",
        "-t1",
        f"-c{connections}",
        f"-d{seconds:g}s",
        "--latency",
        "-s",
        str(HERE / "plan_post.lua"),
        url + "/v1/plan",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1))  # type: ignore[union-attr]
    total = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    bad = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    non2xx = int(bad.group(1)) if bad else 0
    pcts = dict(re.findall(r"^\s+(50|99)%\s+(\S+)$", out, re.M))
    ok_rps = rps * (total - non2xx) / total if total else 0.0
    return {
        "requests": total,
        "req/s (2xx)": ok_rps,
        "p50 ms": _ms(pcts["50"]),
        "p99 ms": _ms(pcts["99"]),
        "non-2xx": non2xx,
    }


async def paced(url: str, rate: float, seconds: float, pool: int = 8) -> dict[str, object]:
    host, port = re.match(r"http://([^:]+):(\d+)", url).groups()  # type: ignore[union-attr]
    rng = random.Random(2)
    conns: asyncio.Queue[tuple[asyncio.StreamReader, asyncio.StreamWriter]] = asyncio.Queue()
    for _ in range(pool):
        conns.put_nowait(await asyncio.open_connection(host, int(port)))
    lat: list[float] = []
    statuses: list[int] = []

    async def one() -> None:
        e = [rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08)]
        body = json.dumps({"goal": {"euler": e}, "backend": "quintic"}).encode()
        head = (
            f"POST /v1/plan HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(body)}\r\n\r\n"
        ).encode()
        t0 = time.perf_counter()
        reader, writer = await conns.get()
        writer.write(head + body)
        status_line = await reader.readline()
        length = 0
        while (line := await reader.readline()) not in (b"\r\n", b""):
            if line.lower().startswith(b"content-length:"):
                length = int(line.split(b":")[1])
        await reader.readexactly(length)
        lat.append(time.perf_counter() - t0)
        statuses.append(int(status_line.split()[1]))
        conns.put_nowait((reader, writer))

    tasks = []
    start = time.perf_counter()
    k = 0
    while (now := time.perf_counter()) - start < seconds:
        due = start + k / rate
        if now < due:
            await asyncio.sleep(due - now)
        tasks.append(asyncio.create_task(one()))
        k += 1
    await asyncio.gather(*tasks)
    lat.sort()
    ok = sum(1 for s in statuses if s == 200)
    return {
        "requests": len(lat),
        "req/s (2xx)": ok / seconds,
        "p50 ms": lat[len(lat) // 2] * 1e3,
        "p99 ms": lat[int(0.99 * len(lat))] * 1e3,
        "non-2xx": len(lat) - ok,
    }


def calibration() -> dict[str, object]:
    """The same plan in-process, timed in this run: the machine's speed right now (shared
    machines vary by tens of per cent from one minute to the next)."""
    import numpy as np

    from planners import get_preset
    from planners.planning import PlanningProblem, plan

    pr = PlanningProblem.create(get_preset("phantomx"), np.radians([3.0, 4.0, -6.0]))
    best = _common.best_of(lambda: plan(pr), 50)
    return {
        "workers": "-",
        "run": "in-process plan (calibration)",
        "requests": 50,
        "req/s (2xx)": 1.0 / best,
        "p50 ms": best * 1e3,
        "p99 ms": float("nan"),
        "non-2xx": 0,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--connections", type=int, default=16)
    args = ap.parse_args()
    if shutil.which("wrk") is None:
        sys.exit("bench_api needs wrk: apt-get install wrk")
    rows = [calibration()]
    for w in args.workers:
        env = {"HEXAPOSE_MAX_QUEUE": str(4 * args.connections)}  # saturation, not rejection
        with live_server_proc(env, workers=w) as (url, proc):
            waited = settled(proc.pid)  # the workers' warm-up (the NLP builds) done first
            subprocess.run(
                [
                    "curl",
                    "-s",
                    "-o",
                    "/dev/null",
                    "-d",
                    '{"goal":{"euler":[0,0,0.01]}}',
                    "-H",
                    "content-type: application/json",
                    url + "/v1/plan",
                ]
            )
            rows.append(
                {
                    "workers": w,
                    "run": f"wrk -c{args.connections}",
                    **saturate(url, args.seconds, args.connections),
                    "warm-up s": waited,
                }
            )
            rows.append(
                {
                    "workers": w,
                    "run": "paced 100 req/s",
                    **asyncio.run(paced(url, 100.0, args.seconds)),
                }
            )
    _common.report("api", rows)
    print(
        f"cpus: {os.cpu_count()}; targets: >= 300 req/s, p99 <= 50 ms at 100 req/s (issue 5); "
        ">= 400 plans/s, p99 <= 30 ms with 2 workers (issue 22)"
    )


if __name__ == "__main__":
    main()
