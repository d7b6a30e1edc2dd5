"""Service hardening against a real uvicorn on loopback: bounded memory and compute per request,
no 500s, a clean process lifecycle, security headers. Every loop is bounded in count and time."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from live import descendants, free_port, live_server, live_server_proc, raw_post, running

from app.main import create_app
from app.settings import Settings
from planners import get_preset

GOAL = {"euler": [0.05, 0.07, -0.1]}
ROOT = Path(__file__).resolve().parent.parent
SLOW = {
    "goal": GOAL,
    "options": {"t_search": "iterative", "iterative_step": 0.0001, "budget_s": 3.0},
    "output": "none",
}


def test_sigkill_of_the_server_leaves_no_worker_behind() -> None:
    with live_server_proc() as (url, proc):
        assert (
            httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}).status_code == 200
        )
        kids = descendants(proc.pid)
        assert len(kids) >= 2  # the forkserver and its workers (and the resource tracker)
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 10
        while running(kids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not running(kids), f"left running: {sorted(running(kids))}"


def test_a_killed_worker_is_replaced() -> None:
    with live_server_proc({"HEXAPOSE_MAX_CONCURRENCY": "1"}) as (url, proc):
        assert (
            httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}).status_code == 200
        )
        forkservers = [
            p
            for p in descendants(proc.pid)
            if b"forkserver" in Path(f"/proc/{p}/cmdline").read_bytes()
        ]
        workers = set().union(*(descendants(p) for p in forkservers))  # forked by the forkserver
        assert workers
        for p in workers:
            os.kill(p, signal.SIGKILL)
        statuses = []
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            r = httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}, timeout=20)
            statuses.append(r.status_code)
            if r.status_code == 200:
                break
            assert r.status_code == 503 and r.headers["retry-after"]
        assert statuses[-1] == 200 and 500 not in statuses, statuses


def test_slow_readers_hold_their_place_not_memory() -> None:
    env = {"HEXAPOSE_MAX_CONCURRENCY": "1", "HEXAPOSE_MAX_QUEUE": "1"}
    with live_server_proc(env) as (url, _):
        port = int(url.rsplit(":", 1)[1])
        big = json.dumps({"goal": GOAL, "options": {"min_duration": 2.0, "dt": 0.0002}}).encode()
        readers = [raw_post(port, big) for _ in range(2)]  # ~13 MB each, never read
        try:
            done = 'hexapose_plans_total{backend="quintic",status="ok"} 2.0'
            deadline = time.monotonic() + 30
            while done not in httpx.get(url + "/metrics").text:  # counted once a job is done
                assert time.monotonic() < deadline, "the two big plans did not finish"
                time.sleep(0.2)
            # both jobs are done: only their unsent answers remain
            r = httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"})
            assert r.status_code == 503  # capacity 2: both held until their last byte is sent
            assert httpx.get(url + "/readyz").status_code == 503
            metrics = httpx.get(url + "/metrics").text
            assert 'hexapose_compute_in_flight{lane="light"} 2.0' in metrics
        finally:
            for s in readers:
                s.close()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if httpx.get(url + "/readyz").status_code == 200:
                break
            time.sleep(0.2)
        assert (
            httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}).status_code == 200
        )


@pytest.mark.alone
def test_abandoned_heavy_work_does_not_block_small_plans() -> None:
    with live_server_proc({"HEXAPOSE_MAX_QUEUE": "8"}) as (url, _):
        port = int(url.rsplit(":", 1)[1])
        heavy = json.dumps({**SLOW, "backends": ["quintic", "quintic", "quintic"]}).encode()
        socks = [raw_post(port, heavy, "/v1/plan/compare") for _ in range(10)]
        time.sleep(0.3)
        for s in socks:
            s.close()  # the clients leave: queued work is dropped, running work ends at budget
        t0 = time.monotonic()
        r = httpx.post(url + "/v1/plan", json={"goal": GOAL, "output": "none"}, timeout=60)
        waited = time.monotonic() - t0
        assert r.status_code == 200 and waited < 10.0, waited  # bounded by one budget, not 40 s


def test_no_500s_for_the_probe_inputs() -> None:
    c = TestClient(create_app(Settings(compute="thread", max_body_bytes=2048)))
    # lone surrogates in a value and in an unknown key: 422 with the input escaped
    for raw in (
        b'{"goal": {"euler": [0, 0, 0]}, "backend": "\\ud800"}',
        b'{"goal": {"euler": [0, 0, 0]}, "zz\\ud800": 1}',
    ):
        r = c.post("/v1/plan", content=raw, headers={"content-type": "application/json"})
        assert r.status_code == 422, r.text
        json.loads(r.text)  # valid JSON
    # an inline robot nested ~250 deep: 422, not a 500 from the worker's re-parse
    deep: dict = {}
    node = deep
    for _ in range(250):
        node["legs"] = {}
        node = node["legs"]
    r = c.post("/v1/plan", json={"goal": GOAL, "robot": deep})
    assert r.status_code in (413, 422), r.text
    small = TestClient(create_app(Settings(compute="thread", max_body_bytes=100_000)))
    r = small.post("/v1/plan", json={"goal": GOAL, "robot": deep})
    assert r.status_code == 422, r.text

    # a chunked body over the cap: 413 (not 400 "error parsing the body")
    def chunks():
        for _ in range(10):
            yield b" " * 1024

    r = c.post("/v1/plan", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413, r.text


def test_security_headers_and_request_ids() -> None:
    with live_server() as url:
        r = httpx.get(url + "/v1/robots")
        assert r.headers["x-content-type-options"] == "nosniff"
        assert r.headers["x-frame-options"] == "DENY" and r.headers["cache-control"] == "no-store"
        assert "server" not in r.headers
        docs = httpx.get(url + "/docs")
        assert "'self'" in docs.headers["content-security-policy"]
        assert (
            httpx.get(url + "/healthz", headers={"x-request-id": "abc-123"}).headers["x-request-id"]
            == "abc-123"
        )
        for bad in ("x" * 200, "a b<script>"):
            rid = httpx.get(url + "/healthz", headers={"x-request-id": bad}).headers["x-request-id"]
            assert rid != bad and len(rid) == 32


def test_api_key_is_checked_before_the_body_and_an_empty_one_is_refused() -> None:
    c = TestClient(create_app(Settings(compute="thread", api_key="lab-key")))
    r = c.post("/v1/plan", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 401  # no detailed 422 without the key
    r = c.post(
        "/v1/plan",
        content=b"{not json",
        headers={"content-type": "application/json", "x-api-key": "lab-key"},
    )
    assert r.status_code == 422
    assert c.get("/healthz").status_code == 200  # probes stay open
    with pytest.raises(ValueError, match="empty"):
        Settings(api_key="  ")
    port = free_port()
    out = subprocess.run(
        [sys.executable, "-m", "app", "serve", "--port", str(port)],
        env={**os.environ, "HEXAPOSE_API_KEY": ""},
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert out.returncode == 2 and "HEXAPOSE_API_KEY" in out.stderr


def test_serve_reads_the_compute_mode_as_the_settings_do(monkeypatch) -> None:
    """``hexapose serve`` decides on its forkserver before pydantic loads (app._lifecycle)."""
    from app._lifecycle import DEFAULT_COMPUTE, compute_from_environment

    monkeypatch.delenv("HEXAPOSE_COMPUTE", raising=False)
    assert compute_from_environment() == DEFAULT_COMPUTE == Settings().compute == "process"
    for name in ("HEXAPOSE_COMPUTE", "hexapose_Compute"):  # pydantic-settings: any case
        monkeypatch.setenv(name, "thread")
        assert compute_from_environment() == Settings().compute == "thread"
        monkeypatch.delenv(name)


def test_serve_honours_host_port_and_compute_from_the_environment() -> None:
    port = free_port()
    env = {"HEXAPOSE_PORT": str(port), "HEXAPOSE_HOST": "127.0.0.1", "HEXAPOSE_COMPUTE": "thread"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--log-level", "warning"],
        env={**os.environ, **env},
        cwd=ROOT,
    )
    try:
        deadline = time.monotonic() + 30
        ok = False
        while time.monotonic() < deadline and not ok:
            try:
                ok = httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200
            except httpx.TransportError:
                time.sleep(0.2)
        assert ok
        r = httpx.post(f"http://127.0.0.1:{port}/v1/plan", json={"goal": {"euler": [0, 0.1, 0]}})
        assert r.status_code == 200 and r.json()["status"] == "ok"
        cmdlines = [Path(f"/proc/{p}/cmdline").read_bytes() for p in running(descendants(proc.pid))]
        assert not any(b"forkserver" in c for c in cmdlines), cmdlines  # threads, no workers
    finally:
        proc.terminate()
        proc.wait(15)


def test_response_size_is_predicted_and_capped() -> None:
    c = TestClient(create_app(Settings(compute="thread", max_response_bytes=1_000_000)))
    body = {"goal": GOAL, "options": {"min_duration": 5, "dt": 0.0001}, "output": "both"}
    t0 = time.monotonic()
    r = c.post("/v1/plan", json=body)
    assert r.status_code == 422 and time.monotonic() - t0 < 10
    d = r.json()["detail"][0]
    assert d["loc"] == ["body", "options", "dt"] and "max_response_bytes" in d["msg"]
    assert len(r.content) < 10_000
    phx = get_preset("phantomx")
    assert phx is not None


def test_a_second_signal_forces_the_exit_and_answers_503() -> None:
    import threading

    out: dict = {}
    with live_server_proc({"HEXAPOSE_MAX_BUDGET_S": "60"}) as (url, proc):
        body = {**SLOW, "options": {**SLOW["options"], "budget_s": 30.0}}

        def go() -> None:
            try:
                r = httpx.post(url + "/v1/plan", json=body, timeout=60)
                out["r"] = (r.status_code, r.text)
            except httpx.HTTPError as e:
                out["r"] = repr(e)

        th = threading.Thread(target=go)
        th.start()
        time.sleep(1.5)  # the job is running in a worker
        proc.send_signal(signal.SIGINT)
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        th.join(30)
        assert proc.wait(15) == 0
    assert out.get("r", (None,))[0] == 503 and "shutting down" in out["r"][1], out


@pytest.mark.alone
def test_budgets_cover_the_whole_request() -> None:
    c = TestClient(create_app(Settings(compute="thread")))
    # a large output whose serialisation alone outlasts a 0.1 s budget: no trajectory comes back
    body = {"goal": GOAL, "options": {"min_duration": 5.0, "dt": 0.0002, "budget_s": 0.1}}
    r = c.post("/v1/plan", json=body)
    out = r.json()
    assert r.status_code == 200 and out["status"] == "budget_exceeded", out.get("message")
    assert "trajectory" not in out and len(r.content) < 200_000
    # compare shares one budget between its back-ends
    slow = {**SLOW, "options": {**SLOW["options"], "budget_s": 2.0}, "backends": ["quintic"] * 8}
    t0 = time.monotonic()
    r = c.post("/v1/plan/compare", json=slow)
    spent = time.monotonic() - t0
    rows = r.json()["rows"]
    assert r.status_code == 200 and len(rows) == 8 and spent < 6.0, spent
    assert all(row["status"] == "budget_exceeded" for row in rows)


def test_no_500s_on_a_live_server() -> None:
    with live_server({"HEXAPOSE_MAX_BODY_BYTES": "4096"}) as url:
        raw = b'{"goal": {"euler": [0, 0, 0]}, "backend": "\\ud800"}'
        r = httpx.post(url + "/v1/plan", content=raw, headers={"content-type": "application/json"})
        assert r.status_code == 422 and "\\ud800" in r.text

        def chunks():
            for _ in range(8):
                yield b" " * 1024

        r = httpx.post(
            url + "/v1/plan", content=chunks(), headers={"content-type": "application/json"}
        )
        assert r.status_code == 413 and "limit" in r.json()["detail"]
        r = httpx.post(url + "/v1/plan", content=b"goal", headers={"content-type": "text/plain"})
        assert r.status_code == 415
