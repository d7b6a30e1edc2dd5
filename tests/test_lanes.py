"""Heavy work does not starve light work, and a request's budget counts from its arrival: a real
uvicorn on loopback with the default lanes (light: one worker per core; heavy: one worker)."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from live import live_server

GOAL = {"euler": [0.05, 0.07, -0.1]}
BUDGET = 6.0
HEAVY = {
    "goal": GOAL,
    "backend": "optimal",
    "output": "none",
    # Ipopt on min_time: each heavy request takes seconds (its first one builds the NLP)
    "options": {"objective": "min_time", "nodes": 40, "solver": "ipopt", "budget_s": BUDGET},
}
LIGHT = {"goal": GOAL, "output": "none"}


@pytest.mark.alone
def test_light_plans_are_answered_while_heavy_ones_run() -> None:
    with live_server() as url, httpx.Client(base_url=url, timeout=60) as c:
        assert c.get("/readyz").json()["lanes"]["heavy"]["workers"] == 1
        heavy: list[tuple[float, httpx.Response]] = []
        lock = threading.Lock()

        def send_heavy(k: int) -> None:
            body = HEAVY
            t0 = time.monotonic()
            r = httpx.post(url + "/v1/plan", json=body, timeout=60)
            with lock:
                heavy.append((time.monotonic() - t0, r))

        threads = [threading.Thread(target=send_heavy, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        time.sleep(0.5)  # the heavy requests are in flight
        state = c.get("/readyz")
        assert state.status_code == 200  # the light lane has room
        assert state.json()["lanes"]["heavy"]["admitted"] >= 1
        light = []
        with ThreadPoolExecutor(4) as pool:
            futures = []
            for _ in range(20):  # 20 req/s for a second
                futures.append(pool.submit(c.post, "/v1/plan", json=LIGHT))
                time.sleep(0.05)
            light = [f.result() for f in futures]
        done_light = time.monotonic()
        assert all(r.status_code == 200 and r.json()["status"] == "ok" for r in light)
        with lock:
            assert len(heavy) < 4  # every light plan was answered while heavy work ran
        for t in threads:
            t.join(60)
        assert len(heavy) == 4 and time.monotonic() > done_light
        for elapsed, r in heavy:
            # answered by its budget (plus a little for the answer): run to it, or refused at
            # once, or refused when its budget ran out in the queue, never after
            assert elapsed <= BUDGET + 1.5, (elapsed, r.status_code, r.text[:200])
            if r.status_code == 503:
                assert int(r.headers["retry-after"]) >= 1
                assert "budget" in r.json()["detail"] or "saturated" in r.json()["detail"]
            else:
                assert r.status_code == 200 and r.json()["status"] in ("ok", "budget_exceeded")
        metrics = c.get("/metrics").text
        assert 'hexapose_queue_wait_seconds_count{lane="heavy"}' in metrics
        assert 'hexapose_queue_wait_seconds_count{lane="light"}' in metrics
        assert 'hexapose_queue_length{lane="heavy"}' in metrics


@pytest.mark.parametrize("lane", ["light", "heavy"])
def test_a_request_that_cannot_start_in_its_budget_is_refused_at_once(lane: str) -> None:
    """The queue's expected wait (its length times the recent job time) against what is left
    of the budget: refused with 503 and a Retry-After, before any work."""
    import asyncio

    from app.compute import ComputeGate, SaturatedError

    async def scenario() -> tuple[bool, SaturatedError]:
        gate = ComputeGate(1, 4, 1, "thread", 1, 4)
        gate.lanes[lane].job_s = 2.0  # recent jobs took 2 s each
        deadline = time.monotonic() + 10.0
        first = asyncio.ensure_future(gate.run(time.sleep, 0.3, lane=lane))
        await asyncio.sleep(0.05)
        with pytest.raises(SaturatedError) as e:
            await gate.run_held(time.sleep, 0.0, lane=lane, deadline=time.monotonic() + 0.5)
        running = not first.done()  # refused while the job ahead still ran: it did not wait
        assert deadline > time.monotonic()
        await first
        return running, e.value

    refused_at_once, err = asyncio.run(scenario())
    assert refused_at_once
    assert err.reason == "budget" and err.lane == lane and err.retry_after >= 2
    assert "was not started" in str(err)


def test_a_request_during_the_warm_up_waits_behind_one_part_not_all(monkeypatch) -> None:
    """A worker's longer warm-up (the optimal back-end's default NLPs) runs one part a job, each
    submitted when the one before ends: a request that arrives meanwhile is queued behind the
    part that runs, not behind every part (the heavy lane has one worker: its queue is FIFO)."""
    import asyncio

    import app.jobs as jobs
    from app.compute import ComputeGate

    log: list[tuple[str, float, float]] = []

    def part(name: str, i: int) -> jobs.JobResult:
        t0 = time.monotonic()
        time.sleep(0.3)
        log.append((f"part {i}", t0, time.monotonic()))
        return jobs.JobResult()

    def request() -> None:
        t0 = time.monotonic()
        log.append(("request", t0, time.monotonic()))

    monkeypatch.setattr(jobs, "warm_up", lambda lane, settings: jobs.JobResult())
    monkeypatch.setattr(
        jobs, "warm_up_parts", lambda lane, s: [("x", i) for i in range(5)] * (lane == "heavy")
    )
    monkeypatch.setattr(jobs, "warm_up_part", part)

    async def scenario() -> None:
        gate = ComputeGate(1, 4, 1, "thread", 1, 4)
        await gate.warm_up(None)
        await gate.run(request, lane="heavy")
        while len(log) < 6:
            await asyncio.sleep(0.05)
        gate.shutdown()

    asyncio.run(scenario())
    order = [what for what, _, _ in sorted(log, key=lambda e: e[1])]
    assert sorted(order) == ["part 0", "part 1", "part 2", "part 3", "part 4", "request"]
    assert order.index("request") <= 2, order  # behind one part (two if the loop stalled)
    assert order[-1] == "part 4"  # the parts in order, all of them, the request among them
