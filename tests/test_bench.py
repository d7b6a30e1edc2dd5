"""Every script in ``bench/`` runs in its smoke mode (HEXAPOSE_BENCH_SMOKE=1: one repeat, small
sizes, results under ``bench/results/smoke/``), so none can break silently. Nothing here is a
timing: the figures are the benches' own business."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
# per script: small arguments where it takes sizes on its command line, and the results' name
SMOKE_ARGS: dict[str, list[str]] = {
    "bench_active_set": ["--repeats", "1"],
    "bench_api": ["--workers", "1", "--seconds", "1", "--connections", "2"],
    "bench_faults": [],
    "bench_kinematics": ["--n", "6000"],
    "bench_mixed": ["--rate", "5", "--seconds", "1", "--heavy", "1", "--nodes", "8"],
    "bench_optimal": ["--repeats", "1", "--nodes", "8"],
    "bench_optimal_solvers": ["--repeats", "1", "--objectives", "min_jerk", "--nodes", "8"],
    "bench_plan": [],
    "bench_ranges": [],
    "bench_simulate": [],
    "bench_ruckig": [],
    "bench_serialise": [],
    "bench_start": [],
    "bench_sweep": ["--items", "4"],
    "bench_toppra": [],
    "bench_workspace": [],
}


def test_every_bench_script_has_a_smoke_run() -> None:
    assert sorted(p.stem for p in BENCH.glob("bench_*.py")) == sorted(SMOKE_ARGS)


@pytest.mark.parametrize("name", sorted(SMOKE_ARGS))
def test_the_bench_runs_in_smoke_mode(name: str) -> None:
    results = BENCH / "results" / "smoke"
    before = {p: p.stat().st_mtime_ns for p in results.glob("*.json")} if results.exists() else {}
    env = {**os.environ, "HEXAPOSE_BENCH_SMOKE": "1"}
    out = subprocess.run(
        [sys.executable, str(BENCH / f"{name}.py"), *SMOKE_ARGS[name]],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=300,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    assert "wrote " in out.stdout, out.stdout
    written = Path(out.stdout.rsplit("wrote ", 1)[1].split()[0])
    assert written.parent == results, written  # never over the real figures
    assert before.get(written) != written.stat().st_mtime_ns  # this run wrote it
    data = json.loads(written.read_text())
    assert data["meta"]["smoke"] is True and data["rows"], data
