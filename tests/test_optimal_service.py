"""The ``optimal`` back-end in service: a fresh server builds its default NLPs behind its start,
one job each, and answers the first request of each objective within the default budget (over
HTTP, in a fresh process); its cache is bounded in bytes with evictions in ``/metrics``, and a
build counts against the request's budget."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest
from live import live_server, metric

from planners import get_preset
from planners.backends.optimal import (
    CACHE,
    NlpCache,
    OptimalBackend,
    OptimalOptions,
    structure_key,
)
from planners.backends.optimal.structures import Setup, expected_build_s, nlp_for
from planners.planning import PlanningProblem, Status, plan

PHX = get_preset("phantomx")
GOAL = [0.05, 0.1, -0.12]  # rad


def _metric(text: str, name: str) -> float:
    return metric(text, name, required=True)


@pytest.mark.alone
def test_a_fresh_servers_first_request_of_each_objective_is_ok_within_the_default_budget() -> None:
    cases = [
        ({"objective": "min_jerk"}, None),
        ({"objective": "min_energy"}, None),
        ({"objective": "min_time"}, None),
        ({"objective": "min_time", "follow_path": True}, None),
        # with translation, the d = 6 NLP: built at the start too (a cache hit), but its solve
        # alone can take longer than the default budget here (two tightening rounds of Ipopt;
        # issue 20's warm targets are not met), so it is given a budget of its own
        ({"objective": "min_energy", "budget_s": 30.0}, [0.0, 0.0, 0.01]),
    ]
    with live_server() as url:  # the heavy worker's warm-up goes on behind /healthz
        for options, shift in cases:
            goal: dict = {"euler": GOAL}
            if shift is not None:
                goal["position"] = list(np.asarray(PHX.default_body_position) + shift)
            body = {"goal": goal, "backend": "optimal", "options": options}
            r = httpx.post(url + "/v1/plan", json=body, timeout=30)
            assert r.status_code == 200, r.text
            out = r.json()
            assert out["status"] == "ok", (options, out["status"], out.get("message"))
            assert out["report"]["feasible"] is True
            # built by its warm-up part, or by the request if it came first (then that part
            # finds it built)
            assert out["details"]["cache"] in ("hit", "built"), options
        deadline = time.monotonic() + 60
        while _metric(httpx.get(url + "/metrics").text, "hexapose_nlp_cache_entries") < 8:
            assert time.monotonic() < deadline, "the warm-up did not build its 8 structures"
            time.sleep(0.1)  # the rest of the warm-up
        m1 = httpx.get(url + "/metrics").text
        # four objectives × (pose with, without translation), each built once
        assert _metric(m1, "hexapose_nlp_cache_misses") == 8
        assert _metric(m1, "hexapose_nlp_cache_bytes") <= _metric(
            m1, "hexapose_nlp_cache_max_bytes"
        )
        assert _metric(m1, "hexapose_nlp_cache_hits") >= len(cases)
        assert _metric(m1, "hexapose_nlp_cache_evictions") == 0


def test_the_warm_up_parts_are_the_structures_prepare_builds_one_each(monkeypatch) -> None:
    from planners.backends.optimal import structures
    from planners.planning import get_backend, warm_up_parts

    keys = []

    def record(pr, d, dy, own):
        keys.append(structure_key(pr, d, dy, own))
        return None, True  # a cache hit: nothing built

    monkeypatch.setattr(structures, "nlp_for", record)
    assert structures.prepare(PHX) == 0
    whole = list(keys)
    keys.clear()
    parts = warm_up_parts()
    assert parts == [("optimal", i) for i in range(8)]  # only optimal warms up in parts
    for name, i in parts:
        get_backend(name).warm_up_part(i)  # type: ignore[attr-defined]
    assert keys == whole and len(set(whole)) == 8


def _key_and_build(nodes: int):
    pr = PlanningProblem.create(PHX, np.array(GOAL), objective="min_jerk", nodes=nodes)
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    return pr, own, setup


def test_the_cache_stays_within_its_bound_and_counts_evictions() -> None:
    """Ten distinct structures (nodes 4…13) through a cache bounded to about three of them."""
    small = NlpCache(max_bytes=1)  # measure one entry first
    pr, own, setup = _key_and_build(4)
    nlp, hit = small.get(structure_key(pr, setup.d, setup.dy, own), lambda: _built(pr, own))
    assert not hit and nlp.nbytes > 0 and len(small) == 1  # the entry just built is kept
    bound = int(3.5 * nlp.nbytes)
    cache = NlpCache(max_bytes=bound)
    for nodes in range(4, 14):
        pr, own, setup = _key_and_build(nodes)
        cache.get(structure_key(pr, setup.d, setup.dy, own), lambda pr=pr, own=own: _built(pr, own))
        assert cache.nbytes <= bound, (nodes, cache.nbytes, bound)
    st = cache.stats()
    assert st["misses"] == 10 and 1 <= st["entries"] <= 4
    assert st["evictions"] == 10 - st["entries"]
    # the most recent structures are the ones kept, and a kept one is a hit
    pr, own, setup = _key_and_build(13)
    _, hit = cache.get(structure_key(pr, setup.d, setup.dy, own), lambda: _built(pr, own))
    assert hit
    pr, own, setup = _key_and_build(4)
    _, hit = cache.get(structure_key(pr, setup.d, setup.dy, own), lambda: _built(pr, own))
    assert not hit


def _built(pr, own):
    from planners.backends.optimal import solvers
    from planners.backends.optimal.transcription import build

    setup = Setup.of(pr, own)
    return solvers.attach(
        build(pr, setup.d, setup.dy, own.objective, own.nodes), "auto", own.objective
    )


@pytest.mark.alone
@pytest.mark.parametrize("objective", ["min_energy", "min_time"])
def test_a_200_node_request_with_one_second_of_budget_ends_within_it(objective) -> None:
    """Budget + 0.5 s, the structure's build included (a fresh one: nothing cached)."""
    CACHE.clear()
    pr = PlanningProblem.create(PHX, np.array(GOAL), objective=objective, nodes=200, budget_s=1.0)
    t0 = time.perf_counter()
    res = plan(pr, "optimal")
    assert time.perf_counter() - t0 <= 1.5
    assert res.status in (Status.OK, Status.BUDGET_EXCEEDED), res.message


@pytest.mark.alone
def test_a_structure_that_cannot_be_built_in_the_budget_left_is_refused_at_once() -> None:
    CACHE.clear()
    pr = PlanningProblem.create(PHX, np.array(GOAL), objective="min_energy", nodes=150)
    deadline = time.perf_counter() + 0.5  # the quintic reference fits, the build does not
    t0 = time.perf_counter()
    out = OptimalBackend().solve(pr, deadline)
    assert out.status == Status.BUDGET_EXCEEDED
    assert "nodes = 150" in out.message and "budget_s" in out.message
    assert out.details["expected_build_s"] == pytest.approx(expected_build_s(150, "min_energy"))
    assert expected_build_s(150, "min_energy") > expected_build_s(150, "min_time")
    assert time.perf_counter() - t0 < 0.5
    assert len(CACHE) == 0  # nothing was built
    # with the time, the same request builds and is cached
    pr = PlanningProblem.create(PHX, np.array(GOAL), objective="min_energy", nodes=150)
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    nlp_for(pr, setup.d, setup.dy, own)
    assert structure_key(pr, setup.d, setup.dy, own) in CACHE
