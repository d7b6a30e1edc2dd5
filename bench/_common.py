"""Shared helpers for bench scripts: one-core setup, timing, table printing and JSON output."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

RESULTS = Path(__file__).parent / "results"
# smoke mode (HEXAPOSE_BENCH_SMOKE=1, as the test suite runs every script): one repeat of each
# timing, the small sizes a script gives for it, results under results/smoke/ (not the figures)
SMOKE = os.environ.get("HEXAPOSE_BENCH_SMOKE") == "1"


def sized(full: Any, smoke: Any) -> Any:
    """``full``, or ``smoke`` in smoke mode."""
    return smoke if SMOKE else full


def best_of(fn: Callable[[], Any], repeats: int = 5) -> float:
    """Best wall time of ``repeats`` calls, seconds (after one warm-up call)."""
    repeats = sized(repeats, 1)
    fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


class Seconds(float):
    """A timed call's own measure of its seconds: a call that returns one (e.g. one stage of a
    plan's ``timings``) is timed by it, not by the wall time of the whole call."""


def backend_seconds(res: Any) -> Seconds:
    """A plan's back-end seconds (its refinements included, every verification excluded)."""
    return Seconds(res.timings["backend"])


def _call(fn: Callable[[], Any]) -> float:
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    return float(out) if isinstance(out, Seconds) else wall


def timed(fn: Callable[[], Any], repeats: int) -> tuple[float, float, list[float]]:
    """(best, median, all) times of ``repeats`` calls, seconds, after one warm-up call: wall
    times, or what a call returns as :class:`Seconds`."""
    repeats = sized(repeats, 1)
    fn()
    ts = [_call(fn) for _ in range(repeats)]
    return min(ts), sorted(ts)[len(ts) // 2], ts


def interleaved(fns: dict[str, Callable[[], Any]], repeats: int) -> dict[str, tuple[float, float]]:
    """(best, median) wall times, seconds, of each of ``fns`` over ``repeats`` rounds that call
    each once in turn (after one warm-up call each): a ratio of two of them then compares calls
    made moments apart, not runs made seconds apart on a machine whose speed drifts. A call
    that returns :class:`Seconds` is timed by them."""
    repeats = sized(repeats, 1)
    for fn in fns.values():
        fn()
    ts: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            ts[k].append(_call(fn))
    return {k: (min(v), sorted(v)[len(v) // 2]) for k, v in ts.items()}


def pin_one_core() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def report(name: str, rows: list[dict[str, Any]]) -> Path:
    """Print ``rows`` as a table and write them with machine info to ``results/<name>.json``."""
    keys = list(dict.fromkeys(k for r in rows for k in r))  # every column, first-seen order
    widths = [max(len(k), *(len(_fmt(r.get(k, ""))) for r in rows)) for k in keys]
    print("  ".join(k.ljust(w) for k, w in zip(keys, widths, strict=True)))
    for r in rows:
        print("  ".join(_fmt(r.get(k, "")).ljust(w) for k, w in zip(keys, widths, strict=True)))
    where = RESULTS / "smoke" if SMOKE else RESULTS
    where.mkdir(parents=True, exist_ok=True)
    out = where / f"{name}.json"
    meta = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": 1,
        "smoke": SMOKE,
    }
    out.write_text(json.dumps({"bench": name, "meta": meta, "rows": rows}, indent=2))
    print(f"wrote {out}")
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
