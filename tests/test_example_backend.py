"""docs/architecture.md's "How to add a back-end", checked: the tiny back-end of
tests/example_backend.py, registered once, is found by every surface — /v1/backends with its
option, the OpenAPI schema, the SDK, the CLI's flags and compare — with no other module edited."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from example_backend import CubicBackend
from hexapose_client import Client, models
from live import live_server

from planners import get_preset
from planners.planning import PlanningProblem, plan, register, unregister

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = {"HEXAPOSE_BACKENDS": "cubic=example_backend:CubicBackend"}
GOAL = [0.05, 0.07, -0.1]


def _env() -> dict[str, str]:
    path = os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")])
    return {**PLUGIN, "PYTHONPATH": path}


@pytest.fixture
def registered():
    register("cubic", CubicBackend)
    yield
    unregister("cubic")


def test_the_core_plans_and_verifies_it(registered) -> None:
    pr = PlanningProblem.create(get_preset("phantomx"), GOAL, cubic_seconds=1.5)
    res = plan(pr, "cubic")
    assert res.ok, res.message
    assert res.duration == 1.5 and res.report is not None and res.report.feasible
    with pytest.raises(ValueError, match=r"options\.cubic_seconds: must be >= 0\.01"):
        PlanningProblem.create(get_preset("phantomx"), GOAL, cubic_seconds=0.0)


def test_its_option_is_in_the_schema_and_refused_out_of_range(registered) -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(compute="thread"))
    schema = app.openapi()["components"]["schemas"]["PlanOptions"]["properties"]["cubic_seconds"]
    assert schema["default"] == 2.0 and schema["minimum"] == 0.01 and schema["maximum"] == 60.0
    with TestClient(app) as c:
        body = {"goal": {"euler": GOAL}, "backend": "cubic", "output": "none"}
        for path in ("/v1/plan", "/v1/simulate"):  # every request that plans knows the option
            r = c.post(path, json={**body, "options": {"cubic_seconds": 100.0}})
            assert r.status_code == 422, path
            assert r.json()["detail"][0]["loc"] == ["body", "options", "cubic_seconds"]
        r = c.post("/v1/simulate", json={**body, "options": {"cubic_seconds": 0.5}})
        assert r.status_code == 200 and r.json()["plan"]["details"]["T"] == 0.5
        assert r.json()["simulation"]["steps"] == round((0.5 + 0.5 + 0.5) / 0.002)


def test_every_surface_finds_it() -> None:
    """A real server with the plug-in (worker processes too), the SDK, compare and the CLI."""
    with live_server(_env()) as url, Client(url) as c:
        info = {b.name: b for b in c.backends()}["cubic"]
        assert [o.name for o in info.options] == ["cubic_seconds"]
        assert info.options[0].help == "cubic: transition time T (s)"
        req = models.PlanRequest(
            goal=models.Pose(euler=GOAL),
            backend="cubic",
            output="none",
            options=models.PlanOptions(cubic_seconds=1.25),
        )
        r = c.plan(req)
        assert r.status == "ok" and r.details["T"] == 1.25
        rows = c.compare(
            models.CompareRequest(goal=models.Pose(euler=GOAL), backends=["cubic", "quintic"])
        ).rows
        assert [(row.backend, row.status) for row in rows] == [("cubic", "ok"), ("quintic", "ok")]
        assert rows[0].duration_s == pytest.approx(2.0)
    env = {**os.environ, **_env()}
    cli = [sys.executable, "-m", "app.cli"]
    helptext = subprocess.run([*cli, "plan", "--help"], env=env, capture_output=True, text=True)
    assert "--cubic-seconds" in helptext.stdout.lower()
    out = subprocess.run(
        [*cli, "plan", "--backend", "cubic", "--cubic-seconds", "1.75", "--yaw", "3"],
        env=env,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert "cubic: ok" in out.stdout and "T = 1.7500 s" in out.stdout
