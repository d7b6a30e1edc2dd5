"""Batch plans and design sweeps: the same rows on a 2-worker LocalCluster as in a plain loop,
resuming from the rows already written, failed tasks retried then recorded, invalid robot
variants and bad items recorded with their error — never a lost row."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

from planners.sweep import Batch, Item, SweepSpec, count, items, run, run_batches, store

ROOT = Path(__file__).resolve().parents[1]
SPEC = {
    "robots": [{"preset": "phantomx", "vary": {"femur": [0.060, 0.065], "tibia": [0.125, 0.14]}}],
    "stances": [None, ["RF", "RR", "LM", "LF", "LR"]],
    "goals": {"random": {"n": 3, "seed": 7, "max_angle": 0.08}},
    "backends": ["quintic", "toppra"],
    "compute": ["plan", "workspace"],
    "workspace": {"range": 0.3, "num": 11},
    "batch_size": 5,
}


def _same(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "compute_s"} for r in rows]


@pytest.fixture(scope="module")
def client():
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_a_cluster_gives_the_plain_loop_s_rows(client) -> None:
    spec = SweepSpec.model_validate(SPEC)
    n = len(items(spec)[0])
    assert n == 4 * 2 * (3 * 2 + 1) == count(spec)  # variants × stances × (goals × back-ends + 1)
    plain = run(spec)
    distributed = run(spec, client)
    assert len(plain) == n and _same(distributed) == _same(plain)
    assert {r["status"] for r in plain if r["kind"] == "plan"} <= {"ok", "infeasible"}
    ws = [r for r in plain if r["kind"] == "workspace"]
    assert all(0.0 < r["feasible_fraction"] <= 1.0 for r in ws)
    longer = [r["T"] for r in plain if r["kind"] == "plan" and r["backend"] == "quintic"]
    assert all(t > 0 for t in longer)


def test_an_interrupted_sweep_resumes_from_the_rows_written(tmp_path: Path) -> None:
    spec = SweepSpec.model_validate({**SPEC, "compute": ["plan"], "backends": ["quintic"]})
    out = tmp_path / "res.parquet"
    writer = store.Writer(out)
    first = run(spec, on_rows=writer)
    part = sorted(out.glob("part-*.parquet"))
    for p in part[len(part) // 2 :]:  # the run "stopped" half-way
        p.unlink()
    kept = store.done_ids(out)
    assert 0 < len(kept) < len(first)
    rest = run(spec, done=kept, on_rows=store.Writer(out))
    assert {r["item_id"] for r in rest}.isdisjoint(kept)
    rows = store.read(out)
    assert len(rows) == len(first) and len({r["item_id"] for r in rows}) == len(first)
    assert _same(sorted(rows, key=lambda r: r["item_id"])) == _same(
        sorted(first, key=lambda r: r["item_id"])
    )


def test_failed_tasks_are_retried_then_recorded(client) -> None:
    broken = Batch(
        {"name": "not a robot"}, {}, (Item("x1", "plan", 0, None, (0, 0, 0), "quintic"),)
    )
    rows = run_batches([broken], client)
    assert len(rows) == 1 and rows[0]["status"] == "error" and rows[0]["attempts"] == 3
    assert "ValidationError" in rows[0]["error"]


def test_invalid_variants_and_bad_items_are_rows_with_their_error() -> None:
    spec = SweepSpec.model_validate(
        {
            "robots": [{"preset": "phantomx", "vary": {"femur": [0.01]}}],  # cannot reach its feet
            "goals": {"list": [[0, 0, 0]]},
            "backends": ["quintic", "nope"],
        }
    )
    rows = run(spec)
    assert [r["status"] for r in rows] == ["error", "error"]
    assert rows[0]["error"].startswith("robot variant {'femur': 0.01}")
    ok = run(SweepSpec.model_validate({"goals": {"list": [[0, 0.05, 0]]}, "backends": ["nope"]}))
    assert ok[0]["status"] == "error" and "unknown backend 'nope'" in ok[0]["error"]


def test_the_command_line_writes_and_resumes(tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "robots:\n  - preset: phantomx\n    vary: {hip_spacing: [0.95, 1.05]}\n"
        "goals:\n  grid: {pitch: {min: -0.05, max: 0.05, num: 3}}\n"
        "backends: [quintic]\nbatch_size: 2\n"
    )
    out = tmp_path / "res.parquet"
    cmd = [sys.executable, "-m", "app.cli", "sweep", str(spec), "--out", str(out), "--workers", "0"]
    first = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert len(store.read(out)) == 6
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert again.returncode == 0 and "resuming: 6 of 6 items" in again.stdout
    assert len(store.read(out)) == 6
    bad = subprocess.run(
        [*cmd[:4], str(tmp_path / "none.yaml"), *cmd[5:]], cwd=ROOT, capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stderr.startswith("error: SPEC:")


def test_the_service_batch_is_the_same_code(tmp_path: Path) -> None:
    from fastapi.testclient import TestClient
    from hexapose_client import models as m

    from app.main import create_app
    from app.settings import Settings

    body = {
        "robots": [{"preset": "phantomx", "vary": {"femur": [0.06, 0.065]}}],
        "goals": {"list": [[0.05, 0.07, -0.1]]},
        "backends": ["quintic", "toppra"],
        "compute": ["plan", "workspace"],
    }
    c = TestClient(create_app(Settings(compute="thread", max_batch_items=10)))
    r = c.post("/v1/batch", json=body)
    assert r.status_code == 200 and r.json()["status"] == "ok" and r.json()["items"] == 6
    assert _same(r.json()["rows"]) == _same(run(SweepSpec.model_validate(body)))
    r = c.post("/v1/batch", json={**body, "goals": {"random": {"n": 4}}})  # 2 × (4 × 2 + 1)
    assert r.status_code == 422 and "max_batch_items = 10" in r.json()["detail"][0]["msg"]
    r = c.post("/v1/batch", json={**body, "robots": [{"file": "/etc/hostname"}]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "robots"]

    # the SDK's copy of the specification is the core's
    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k != "title"}
        return [strip(v) for v in x] if isinstance(x, list) else x

    assert strip(m.SweepSpec.model_json_schema()) == strip(SweepSpec.model_json_schema())


def test_ranges_end_where_a_dense_scan_finds_the_first_failure() -> None:
    import json

    import numpy as np

    from planners import Stance, get_preset
    from planners.workspace import check_pose

    spec = SweepSpec.model_validate({"compute": ["ranges"], "stances": [["RF", "RR", "LM"]]})
    (row,) = run(spec)
    robot = get_preset("phantomx")
    stance = Stance.default(robot, ["RF", "RR", "LM"])
    p0 = robot.default_body_position
    binding = json.loads(row["ranges_binding"])
    for k, axis in enumerate(("yaw", "pitch", "roll", "x", "y", "z")):
        span = 0.6 if k < 3 else 0.1
        for end in ("min", "max"):
            edge = row[f"{axis}_{end}"]
            d = np.zeros(6)
            d[k] = 1.0

            def ok(v: float, d=d) -> bool:
                return not check_pose(robot, stance, p0 + v * d[3:], v * d[:3]).failures

            if abs(edge) < span * (1 - 1e-9):  # a limit inside the span: fails just past it
                assert ok(edge * (1 - 1e-6)) and not ok(edge * (1 + 1e-6)), (axis, end, edge)
                assert f"{axis}_{end}" in binding
            else:
                assert all(ok(v) for v in np.linspace(0.0, edge, 41)), (axis, end)
