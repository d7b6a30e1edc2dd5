"""Light plans while heavy ones run: quintic plans at a paced rate against a fresh server whose
heavy lane holds ``optimal`` requests with the maximum budget.

Run: ``python bench/bench_mixed.py [--rate 20] [--seconds 20] [--heavy 4] [--budget 30]``.
Default settings of the service (this machine: light lane one worker per core, heavy lane one
worker). The heavy requests are ``min_time`` on 120–123 nodes (each its own NLP structure), sent
together; the light ones start a second later and are paced by the asyncio client of
``bench_api.py``. Target (issue 21): light p99 ≤ 100 ms at 20 req/s while the heavy requests are
in flight, and every heavy request answered by its budget (run to it, or refused with 503).
"""

from __future__ import annotations

import argparse
import asyncio
import threading
import time
from typing import Any

import _common
import httpx
from bench_api import live_server, paced


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--heavy", type=int, default=4)
    ap.add_argument("--budget", type=float, default=30.0)
    ap.add_argument("--nodes", type=int, default=120)
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    with live_server() as url:
        heavy: list[dict[str, Any]] = []

        def send(k: int) -> None:
            body = {
                "goal": {"euler": [0.05, 0.07, -0.1]},
                "backend": "optimal",
                "output": "none",
                "options": {
                    "objective": "min_time",
                    "nodes": args.nodes + k,
                    "budget_s": args.budget,
                },
            }
            t0 = time.monotonic()
            r = httpx.post(url + "/v1/plan", json=body, timeout=args.budget + 60)
            status = r.json().get("status") if r.status_code == 200 else r.status_code
            heavy.append(
                {
                    "class": "heavy",
                    "request": k,
                    "answer": status,
                    "latency s": time.monotonic() - t0,
                    "over budget s": time.monotonic() - t0 - args.budget,
                }
            )

        threads = [threading.Thread(target=send, args=(k,)) for k in range(args.heavy)]
        for t in threads:
            t.start()
        time.sleep(1.0)
        in_flight = httpx.get(url + "/readyz").json()["lanes"]["heavy"]["admitted"]
        light = asyncio.run(paced(url, args.rate, args.seconds))
        still = sum(t.is_alive() for t in threads)
        for t in threads:
            t.join()
        rows.append(
            {
                "class": "light (quintic)",
                "rate req/s": args.rate,
                **light,
                "heavy in flight at start": in_flight,
                "heavy still in flight at end": still,
            }
        )
        rows.extend(sorted(heavy, key=lambda r: r["request"]))
    _common.report("mixed", rows)
    print("target: light p99 <= 100 ms while the heavy requests run; heavy answered by budget")


if __name__ == "__main__":
    main()
