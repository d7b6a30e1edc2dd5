"""The service in-process (FastAPI's TestClient and httpx over ASGI)."""

from __future__ import annotations

import asyncio
import base64
import json
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from planners import Stance, get_preset

ROOT = Path(__file__).resolve().parent.parent
GOAL = {"euler": [0.05, 0.07, -0.1]}


def client(**settings) -> TestClient:
    return TestClient(create_app(Settings(**{"compute": "thread", **settings})))


@pytest.fixture(scope="module")
def api() -> TestClient:
    return client()


def test_plan_ok_with_columns_and_ros(api) -> None:
    r = api.post("/v1/plan", json={"goal": GOAL, "output": "both"})
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["report"]["feasible"]
    tr = body["trajectory"]
    n = len(tr["times"])
    assert (
        tr["joint_names"][:3] == ["RF.coxa", "RF.femur", "RF.tibia"]
        and len(tr["joint_names"]) == 18
    )
    assert np.array(tr["positions"]).shape == (n, 18)
    ros = body["ros"]
    vendor = get_preset("phantomx").joint_names
    assert len(ros["points"]) == n and ros["joint_names"] == [vendor[j] for j in tr["joint_names"]]
    assert ros["header"] == {"frame_id": "base_link", "stamp": {"sec": 0, "nanosec": 0}}
    # effort: the quasi-static torques the verifier checks, within the torque limit
    effort = np.array([p["effort"] for p in ros["points"]])
    assert effort.shape == (n, 18) and 0 < np.abs(effort).max() <= 1.8
    last = ros["points"][-1]["time_from_start"]
    assert last["sec"] + last["nanosec"] * 1e-9 == pytest.approx(tr["times"][-1], abs=1e-9)
    assert ros["points"][5]["positions"] == tr["positions"][5]
    assert body["details"]["bounds"]["binding"]["limit"] == "acceleration"
    assert r.headers["x-request-id"]


def test_infeasible_is_200_with_status_and_cause(api) -> None:
    r = api.post("/v1/plan", json={"goal": {"euler": [0, 0.7, 0]}})
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "infeasible" and "trajectory" not in body
    v = body["details"]["violation"]
    assert v["constraint"] and v["leg"] and 0 < v["fraction"] < 1


@pytest.mark.parametrize(
    ("raw", "field"),
    [
        ('{"goal": {"euler": [0, NaN, 0]}}', "euler"),
        ('{"goal": {"euler": [0, Infinity, 0]}}', "euler"),
        ('{"goal": {"euler": [0, 0]}}', "euler"),
        ('{"goal": {"euler": [0, 0, 0]}, "options": {"dt": -1}}', "dt"),
        ('{"goal": {"euler": [0, 0, 0]}, "stance": {"support": ["RF", "XX", "LM"]}}', "support"),
        ('{"goal": {"euler": [0, 0, 0]}, "bogus": 1}', "bogus"),
    ],
)
def test_malformed_input_is_422_naming_the_field(api, raw, field) -> None:
    r = api.post("/v1/plan", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    locs = [".".join(map(str, e["loc"])) for e in r.json()["detail"]]
    assert any(field in loc for loc in locs), locs


def test_core_errors_name_the_field(api) -> None:
    r = api.post("/v1/plan", json={"goal": GOAL, "robot": "hexbot"})
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "robot"] and "hexbot" in d["msg"] and "phantomx" in d["msg"]
    desc = api.get("/v1/robots/phantomx").json()
    desc["links"]["femur"] = -0.065
    r = api.post("/v1/plan", json={"goal": GOAL, "robot": desc})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "robot", "links", "femur"]
    r = api.post("/v1/plan", json={"goal": GOAL, "backend": "warp"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "backend"]
    line = {"RF": [0.2, 0.2, 0], "RM": [0.2, 0, 0], "RR": [0.2, -0.2, 0]}
    stance = {"support": ["RF", "RM", "RR"], "feet_world": line}
    r = api.post("/v1/plan", json={"goal": GOAL, "stance": stance})
    assert r.status_code == 422 and "collinear" in r.text
    assert r.json()["detail"][0]["loc"] == ["body", "stance"]
    r = api.post("/v1/plan", json={"goal": GOAL, "stance": {"support": ["RF", "RM", "RR"]}})
    body = r.json()  # all three on one side: the CoM is outside the polygon
    assert r.status_code == 200 and body["details"]["violation"]["constraint"] == "stability"


def test_full_description_round_trips_as_robot(api) -> None:
    desc = api.get("/v1/robots/pxmark4").json()
    assert "sources" in desc
    r = api.post("/v1/plan", json={"goal": {"euler": [0.02, 0.03, -0.03]}, "robot": desc})
    assert r.status_code == 200 and r.json()["status"] == "ok"
    assert api.get("/v1/robots/nope").status_code == 404
    names = [x["name"] for x in api.get("/v1/robots").json()]
    assert names == ["phantomx", "pxmark4"]
    backends = {b["name"]: b for b in api.get("/v1/backends").json()}
    assert backends["quintic"]["moving_start"] and backends["step"]["baseline"]


def test_body_over_limit_is_413() -> None:
    c = client(max_body_bytes=2048)
    big = {"goal": GOAL, "robot": "phantomx", "pad": "x" * 5000}
    r = c.post("/v1/plan", json=big)
    assert r.status_code == 413 and "2048" in r.json()["detail"]


def test_caps_are_422_naming_the_cap() -> None:
    c = client(max_grid_points=1000, max_samples=100)
    grid = {
        "pitch": {"min": -0.2, "max": 0.2, "num": 50},
        "roll": {"min": -0.2, "max": 0.2, "num": 50},
    }
    r = c.post("/v1/workspace", json={"grid": grid})
    assert r.status_code == 422 and "max_grid_points" in r.text
    r = c.post("/v1/plan", json={"goal": GOAL, "options": {"duration": 10, "dt": 0.001}})
    assert r.status_code == 422 and "max_samples" in r.text
    r = c.post("/v1/plan", json={"goal": GOAL, "options": {"budget_s": 1000}})
    assert r.status_code == 422 and "max_budget_s" in r.text


def test_budget_exceeded_returns_in_time(api) -> None:
    req = {
        "goal": GOAL,
        "options": {"t_search": "iterative", "iterative_step": 1e-4, "budget_s": 0.1},
    }
    r = api.post("/v1/plan", json=req)
    assert r.status_code == 200 and r.json()["status"] == "budget_exceeded"
    assert r.json()["compute_time_s"] < 1.0
    grid = {
        "yaw": {"min": -0.3, "max": 0.3, "num": 101},
        "pitch": {"min": -0.3, "max": 0.3, "num": 101},
        "roll": {"min": -0.3, "max": 0.3, "num": 101},
    }
    r = api.post("/v1/workspace", json={"grid": grid, "budget_s": 0.05})  # the map needs ~0.5 s
    body = r.json()
    assert r.status_code == 200 and body["status"] == "budget_exceeded"
    assert body["evaluated_fraction"] < 1 and body["compute_time_s"] < 1.0


def test_saturation_gives_503_with_retry_after() -> None:
    app = create_app(Settings(compute="thread", max_concurrency=1, max_queue=0, retry_after_s=3))
    slow = {"goal": GOAL, "options": {"t_search": "iterative", "iterative_step": 0.002}}

    async def go() -> list[httpx.Response]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as c:
            return await asyncio.gather(*(c.post("/v1/plan", json=slow) for _ in range(4)))

    codes = sorted(r.status_code for r in asyncio.run(go()))
    assert codes[0] == 200 and 503 in codes
    r503 = next(r for r in asyncio.run(go()) if r.status_code == 503)
    assert r503.headers["retry-after"] == "3"


def test_api_key_and_cors() -> None:
    c = client(api_key="s3cret")
    assert c.post("/v1/plan", json={"goal": GOAL}).status_code == 401
    assert c.post("/v1/plan", json={"goal": GOAL}, headers={"x-api-key": "nope"}).status_code == 401
    assert (
        c.post("/v1/plan", json={"goal": GOAL}, headers={"x-api-key": "s3cret"}).status_code == 200
    )
    assert c.get("/healthz").status_code == 200  # probes stay open
    pre = {"origin": "http://lab.example", "access-control-request-method": "POST"}
    assert "access-control-allow-origin" not in client().options("/v1/plan", headers=pre).headers
    cors = client(cors_origins=["http://lab.example"]).options("/v1/plan", headers=pre)
    assert cors.headers["access-control-allow-origin"] == "http://lab.example"


def test_compare_side_by_side(api) -> None:
    r = api.post("/v1/plan/compare", json={"goal": GOAL})
    assert r.status_code == 200
    rows = {row["backend"]: row for row in r.json()["rows"]}
    assert set(rows) == {"quintic", "toppra", "ruckig", "linear", "step"}
    q, lin = rows["quintic"], rows["linear"]
    assert q["status"] == "ok" and lin["status"] == "infeasible"
    assert 0 < q["peak_velocity_ratio"] < 1  # the quintic here is acceleration-bound
    assert lin["peak_velocity_ratio"] == pytest.approx(1.0, abs=1e-3)  # its T is velocity-bound
    assert lin["rms_jerk"] > q["rms_jerk"] > 0
    assert q["energy_j"] > 0 and q["min_stability_margin_m"] > 0.1
    r = api.post("/v1/plan/compare", json={"goal": GOAL, "backends": ["quintic", "nope"]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "backends", 1]


def test_workspace_with_png(api) -> None:
    grid = {
        "pitch": {"min": -0.4, "max": 0.4, "num": 41},
        "roll": {"min": -0.4, "max": 0.4, "num": 41},
    }
    r = api.post("/v1/workspace", json={"grid": grid, "png": True})
    body = r.json()
    assert r.status_code == 200 and body["status"] == "ok" and body["shape"] == [1, 1, 1, 1, 41, 41]
    assert 0 < body["feasible_fraction"] < 1 and body["failure_counts"]
    assert base64.b64decode(body["png_base64"])[:4] == b"\x89PNG"
    assert "mask_bits_base64" not in body
    r = api.post("/v1/workspace", json={"grid": grid, "mask": True}).json()
    bits = np.frombuffer(base64.b64decode(r["mask_bits_base64"]), dtype=np.uint8)
    mask = np.unpackbits(bits)[: 41 * 41].astype(bool).reshape(r["shape"])
    assert mask.mean() == pytest.approx(r["feasible_fraction"])
    assert mask[0, 0, 0, 0, 20, 20] and not mask[0, 0, 0, 0, 0, 0]  # level in, corner out
    from planners.workspace import GridSpec, map_workspace

    a = np.linspace(-0.4, 0.4, 41)
    phx = get_preset("phantomx")
    direct = map_workspace(phx, Stance.default(phx), GridSpec(np.zeros(1), a, a)).mask
    assert np.array_equal(mask, direct)


def test_ik_fk_and_pose_estimate_round_trip(api) -> None:
    pose = {"euler": [0.03, 0.04, -0.05], "position": [0.005, -0.004, 0.095]}
    ik = api.post("/v1/kinematics/ik", json={"pose": pose}).json()["legs"]
    assert all(leg["reachable"] and leg["within_limits"] for leg in ik.values())
    q = {leg: v["q"] for leg, v in ik.items()}
    fk = api.post("/v1/kinematics/fk", json={"q": q, "pose": pose}).json()["feet"]
    stance = Stance.default(get_preset("phantomx"))
    for i, leg in enumerate(stance.support):
        np.testing.assert_allclose(fk[leg]["world"], stance.feet_world[i], atol=1e-12)
    feet_world = {leg: fk[leg]["world"] for leg in ("RF", "RR", "LM", "LF")}
    est = api.post(
        "/v1/pose/estimate", json={"q": {k: q[k] for k in feet_world}, "feet_world": feet_world}
    ).json()
    np.testing.assert_allclose(est["position"], pose["position"], atol=1e-12)
    np.testing.assert_allclose(est["euler"], pose["euler"], atol=1e-12)
    far = api.post("/v1/kinematics/ik", json={"feet_hip": {"RF": [0.5, 0, 0]}}).json()["legs"]["RF"]
    assert not far["reachable"] and "too far" in far["reason"] and far["q"] is None


def test_health_ready_metrics(api) -> None:
    assert api.get("/healthz").json()["status"] == "ok"
    assert api.get("/readyz").status_code == 200
    api.post("/v1/plan", json={"goal": GOAL})
    text = api.get("/metrics").text
    assert 'hexapose_plans_total{backend="quintic",status="ok"}' in text
    assert 'hexapose_http_requests_total{method="POST",route="/v1/plan",status="200"}' in text


def test_docs_are_served_without_a_cdn(api) -> None:
    html = api.get("/docs").text
    assert "/static-offline-docs/swagger-ui-bundle.js" in html and "cdn" not in html.lower()
    assert api.get("/static-offline-docs/swagger-ui-bundle.js").status_code == 200
    assert "redoc.standalone.js" in api.get("/redoc").text
    # a sampled trajectory is long JSON, which Swagger UI's highlighter colours slowly
    assert '"syntaxHighlight": false' in html


def test_openapi_file_matches_the_code() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "export_openapi.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    spec = json.loads((ROOT / "openapi" / "openapi.json").read_text())
    plan_responses = spec["paths"]["/v1/plan"]["post"]["responses"]
    assert {"200", "413", "422", "503"} <= set(plan_responses)
    assert spec["paths"]["/v1/plan"]["post"]["operationId"] == "plan-plan_posture"


def test_first_use_contract_fixes(api) -> None:
    # a goal needs its pose: {} is not read as "no move"
    r = api.post("/v1/plan", json={"goal": {}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "euler"
    # a wrong content type is 415, not 422
    r = api.post("/v1/plan", content=b"goal=1", headers={"content-type": "text/plain"})
    assert r.status_code == 415 and "application/json" in r.json()["detail"]
    # every failing field of an inline robot is listed, not only the first
    robot = get_preset("phantomx").to_dict()
    robot["links"] = {"coxa": -1.0, "femur": -2.0, "tibia": -3.0}
    r = api.post("/v1/plan", json={"goal": GOAL, "robot": robot})
    locs = [e["loc"] for e in r.json()["detail"]]
    assert r.status_code == 422 and len(locs) == 3, locs
    assert {loc[-1] for loc in locs} == {"coxa", "femur", "tibia"}


def test_sample_cap_is_one_answer_for_fixed_and_minimal_durations() -> None:
    c = client(max_samples=1000)
    slow = {"acceleration": {"coxa": 1e-4, "femur": 1e-4, "tibia": 1e-4}}
    for body in (
        {"goal": GOAL, "options": {"duration": 20, "dt": 0.001}},  # fixed T
        {"goal": GOAL, "options": {"dt": 0.001}, "limits": slow},  # minimal T, found long
    ):
        r = c.post("/v1/plan", json=body)
        assert r.status_code == 422, r.text
        d = r.json()["detail"][0]
        assert d["loc"] == ["body", "options", "dt"] and "over the cap of 1000" in d["msg"]
        assert "larger dt" in d["msg"] and "'none'" in d["msg"]
        assert d["input"]["samples"] > 1000 and d["input"]["max_samples"] == 1000
        # the report alone is not capped
        r = c.post("/v1/plan", json={**body, "output": "none"})
        assert r.status_code == 200 and r.json()["status"] == "ok", r.text


def test_every_openapi_example_answers_200(api) -> None:
    spec = api.get("/openapi.json").json()
    seen = 0
    for path, ops in spec["paths"].items():
        post = ops.get("post")
        if post is None:
            continue
        examples = post["requestBody"]["content"]["application/json"].get("examples")
        assert examples, f"POST {path} has no request examples"
        for name, ex in examples.items():
            r = api.post(path, json=ex["value"])
            assert r.status_code == 200, (path, name, r.text[:300])
            seen += 1
    assert seen >= 9


def test_toppra_through_the_api(api) -> None:
    r = api.post("/v1/plan", json={"goal": GOAL, "backend": "toppra", "output": "none"})
    body = r.json()
    assert r.status_code == 200 and body["status"] == "ok", body
    assert body["details"]["gridpoints"]["stages"] == 200 and "phase_plane" in body["details"]
    jerk = {"coxa": 100.0, "femur": 100.0, "tibia": 100.0}
    r = api.post("/v1/plan", json={"goal": GOAL, "backend": "toppra", "limits": {"jerk": jerk}})
    assert r.status_code == 422
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "limits", "jerk"] and "quintic" in d["msg"]
    info = {b["name"]: b for b in api.get("/v1/backends").json()}
    assert info["toppra"]["jerk_limits"] is False and info["quintic"]["jerk_limits"] is True
    rows = api.post("/v1/plan/compare", json={"goal": GOAL}).json()["rows"]
    by = {row["backend"]: row for row in rows}
    assert set(by) == {"quintic", "toppra", "ruckig", "linear", "step"}
    assert by["toppra"]["duration_s"] < by["quintic"]["duration_s"]


def test_optimal_through_the_api(api) -> None:
    # 12 nodes: the worker's cold NLP build fits the 30 s budget cap even on a loaded machine
    body = {
        "goal": GOAL,
        "backend": "optimal",
        "output": "none",
        "options": {"objective": "min_energy", "nodes": 12, "budget_s": 30},
    }
    r = api.post("/v1/plan", json=body)
    out = r.json()
    assert r.status_code == 200 and out["status"] == "ok", out
    assert out["details"]["objective"] == "min_energy"
    assert out["report"]["torque_model"] == "foot_forces"
    checks = {c["name"]: c["status"] for c in out["report"]["checks"]}
    assert checks["force_balance"] == checks["friction_cone"] == "passed"
    body["options"]["objective"] = "fastest"
    r = api.post("/v1/plan", json=body)
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "options", "objective"]


def test_a_solver_that_cannot_answer_the_objective_is_422_on_options_solver(api) -> None:
    body = {"goal": GOAL, "backend": "optimal"}
    body["options"] = {"objective": "min_time", "solver": "sqpmethod"}
    r = api.post("/v1/plan", json=body)
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["loc"][-2:] == ["options", "solver"] and "min_jerk only" in d["msg"]
