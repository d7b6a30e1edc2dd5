"""Sweep throughput: items/s in a plain loop in one process, and on a LocalCluster of 1 and 2
workers, with the default batching (64 items a task) and with one item a task (the scheduler's
overhead per task).

Run: ``python bench/bench_sweep.py [--items 400]``. Items: quintic plans of phantomx to random
goals (|angles| ≤ 0.1 rad), the default options, no output samples.
"""

from __future__ import annotations

import argparse
import time

import _common
from distributed import Client, LocalCluster

from planners.sweep import SweepSpec, run


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--items", type=int, default=400)
    args = ap.parse_args()

    def spec(batch: int) -> SweepSpec:
        return SweepSpec.model_validate(
            {"goals": {"random": {"n": args.items, "seed": 3}}, "batch_size": batch}
        )

    rows = []
    t0 = time.perf_counter()
    plain = run(spec(64))
    base = time.perf_counter() - t0
    rows.append(
        {
            "run": "plain loop, one process",
            "workers": 0,
            "items/task": 64,
            "items": len(plain),
            "s": base,
            "items/s": len(plain) / base,
            "vs plain": 1.0,
        }
    )
    # smoke: one cluster (each takes seconds to start), two workers and a task per item
    for workers, batch in _common.sized(((1, 64), (2, 64), (2, 1)), ((2, 1),)):
        with (
            LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            Client(cluster) as client,
        ):
            run(spec(batch), client)  # warm: the workers import the project once
            t0 = time.perf_counter()
            out = run(spec(batch), client)
            s = time.perf_counter() - t0
        assert [r["status"] for r in out] == [r["status"] for r in plain]
        rows.append(
            {
                "run": f"LocalCluster, {workers} worker(s)",
                "workers": workers,
                "items/task": batch,
                "items": len(out),
                "s": s,
                "items/s": len(out) / s,
                "vs plain": base / s,
            }
        )
    _common.report("sweep", rows)


if __name__ == "__main__":
    main()
