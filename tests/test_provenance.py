"""How each answer was made: versions, the effective options, the verifier's grid, hashes of the
robot and the request, and seconds by stage (also in ``Server-Timing``); the same request on the
same versions gives the same bytes apart from those timings."""

from __future__ import annotations

import hashlib
import json
from importlib.metadata import version

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

GOAL = {"euler": [0.05, 0.1, -0.12]}


@pytest.fixture(scope="module")
def api():
    with TestClient(create_app(Settings(compute="thread"))) as c:
        yield c


def _without_timings(body: dict) -> dict:
    body = json.loads(json.dumps(body))
    body.pop("compute_time_s")
    body["provenance"].pop("timings_s")
    body["details"].pop("queue_wait_s", None)
    for a in body["details"].get("attempts", []):
        a.pop("seconds")
    return body


@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig", "auto"])
def test_the_same_request_gives_the_same_bytes_apart_from_timings(api, backend) -> None:
    req = {"goal": GOAL, "backend": backend, "output": "both"}
    a, b = (api.post("/v1/plan", json=req) for _ in range(2))
    assert a.status_code == b.status_code == 200
    assert a.json()["status"] == "ok"
    assert _without_timings(a.json()) == _without_timings(b.json())
    assert json.dumps(_without_timings(a.json())) == json.dumps(_without_timings(b.json()))


def test_the_provenance_names_versions_options_grid_and_hashes(api) -> None:
    req = {"goal": GOAL, "backend": "quintic", "options": {"n_points": 11}, "output": "none"}
    r = api.post("/v1/plan", json=req)
    prov = r.json()["provenance"]
    for pkg in ("hexapose", "numpy", "scipy", "toppra", "ruckig", "casadi"):
        assert prov["versions"][pkg] == version(pkg)
    assert prov["options"]["n_points"] == 11 and prov["options"]["dt"] is None
    assert prov["options"]["t_search"] == "closed_form"  # the back-end's own, default filled
    assert prov["verified_on"]["grid"] == "dense" and prov["verified_on"]["samples"] >= 201
    assert set(prov["timings_s"]) == {"problem", "backend", "verification", "output"}
    assert all(v >= 0 for v in prov["timings_s"].values())
    for key in ("robot_sha256", "request_sha256"):
        assert len(prov[key]) == 64 and int(prov[key], 16) >= 0
    # the header has every stage, the serialisation after the body's own
    stages = dict(part.split(";dur=") for part in r.headers["server-timing"].split(", "))
    assert {"problem", "backend", "verification", "output", "serialisation"} <= set(stages)
    assert all(float(v) >= 0 for v in stages.values())


def test_the_hashes_follow_the_robot_and_the_request(api) -> None:
    def prov(req):
        return api.post("/v1/plan", json={"output": "none", **req}).json()["provenance"]

    base = prov({"goal": GOAL})
    other_goal = prov({"goal": {"euler": [0.05, 0.1, -0.11]}})
    other_robot = prov({"goal": GOAL, "robot": "pxmark4"})
    assert other_goal["robot_sha256"] == base["robot_sha256"]
    assert other_goal["request_sha256"] != base["request_sha256"]
    assert other_robot["robot_sha256"] != base["robot_sha256"]
    # the request hash is of the validated request, as canonical JSON
    from hexapose_client import models as m

    req = m.PlanRequest.model_validate({"goal": GOAL, "output": "none"}).model_dump(mode="json")
    text = json.dumps(req, sort_keys=True, separators=(",", ":"))
    assert base["request_sha256"] == hashlib.sha256(text.encode()).hexdigest()
    # the robot's, of its description as canonical JSON (computed once per robot)
    from planners import get_preset

    robot = json.dumps(get_preset("phantomx").to_dict(), sort_keys=True, separators=(",", ":"))
    assert base["robot_sha256"] == hashlib.sha256(robot.encode()).hexdigest()
    from planners.provenance import robot_sha256

    changed = get_preset("phantomx").model_copy(update={"mass": 2.5})
    assert robot_sha256(changed) != robot_sha256(get_preset("phantomx")) == base["robot_sha256"]


def test_compare_rows_carry_their_provenance(api) -> None:
    r = api.post("/v1/plan/compare", json={"goal": GOAL, "backends": ["quintic", "toppra"]})
    rows = r.json()["rows"]
    assert [row["provenance"]["options"].get("gridpoints", "-") for row in rows] == ["-", None]
    assert rows[0]["provenance"]["request_sha256"] == rows[1]["provenance"]["request_sha256"]
