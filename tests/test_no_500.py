"""No 500 for any input the schema accepts: limits from the whole accepted range, tiny, huge and
mixed, to every back-end through the API; durations past the longest transition planned; Ruckig's
failures in words. Every answer is a 200 with a status or a 4xx naming a field."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from app.main import create_app
from app.settings import Settings
from planners import get_preset
from planners.planning import MAX_T, output_sample_count, verification_grid

GOAL = {"euler": [0.05, 0.07, -0.1]}
STATUSES = {"ok", "infeasible", "limits_too_tight", "budget_exceeded", "solver_failed"}
FAST = ["quintic", "toppra", "ruckig", "linear", "step"]


@pytest.fixture(scope="module")
def api() -> TestClient:
    return TestClient(create_app(Settings(compute="thread")), raise_server_exceptions=False)


def _answer(api: TestClient, body: dict) -> dict:
    r = api.post("/v1/plan", json=body)
    assert r.status_code != 500, r.text
    if r.status_code == 200:
        out = r.json()
        assert out["status"] in STATUSES
        assert "[ruckig]" not in out.get("message", "")  # no raw library dump
        return out
    assert 400 <= r.status_code < 500, r.text
    loc = r.json()["detail"][0]["loc"]
    assert loc[0] == "body" and len(loc) >= 2, loc  # names the field
    return {"status": r.status_code, "loc": loc}


def tiny(v: float) -> dict[str, float]:
    return {"coxa": v, "femur": v, "tibia": v}


@pytest.mark.parametrize("backend", [*FAST, "optimal"])
@pytest.mark.parametrize("kind", ["velocity", "acceleration", "jerk", "torque"])
def test_a_limit_near_zero_is_a_status_or_a_field(api: TestClient, backend: str, kind: str) -> None:
    out = _answer(
        api, {"goal": GOAL, "backend": backend, "output": "none", "limits": {kind: tiny(1e-300)}}
    )
    too_tight = (
        {"quintic", "ruckig", "optimal"}
        | ({"linear"} if kind == "velocity" else set())
        | ({"toppra"} if kind != "jerk" else set())
    )
    if backend in too_tight:
        # no duration helps: said so, naming the limit and the joint
        assert out["status"] == "limits_too_tight", out
        named = kind.replace("_", " ") + " limit of"
        assert named in out["message"] or "quasi-static torque" in out["message"], out["message"]
    if backend == "toppra" and kind == "jerk":
        assert out["loc"] == ["body", "limits", "jerk"]


def test_durations_and_sample_counts_never_overflow() -> None:
    assert len(verification_grid(1e300)) == 20_001
    assert output_sample_count(1e300, 1e-4) > 10**12
    assert output_sample_count(float("inf"), 0.01) > 10**12
    assert MAX_T == 3600.0


def test_ruckig_failures_are_in_words(api: TestClient) -> None:
    heavy = json.loads(get_preset("phantomx").model_dump_json())
    heavy["mass"] *= 20  # the femurs cannot hold it at rest
    out = _answer(api, {"goal": GOAL, "backend": "ruckig", "output": "none", "robot": heavy})
    assert out["status"] == "limits_too_tight"
    assert out["message"].startswith("no timing meets the limits: the quasi-static torque of")
    at_rest = out["details"]["torque_at_rest"]
    assert at_rest["joint"].endswith(".femur")
    robot = type(get_preset("phantomx")).model_validate(heavy)
    femur_cap = min(robot.torque_max[1], robot.tau_stall[1])  # the tighter of the two
    assert at_rest["limit_nm"] == pytest.approx(femur_cap, rel=1e-12)
    assert at_rest["value_nm"] >= at_rest["limit_nm"]
    assert f"over its {femur_cap:.3f} N·m limit" in out["message"]
    # a start far faster than the limits: an answer, not a dump
    fast = {"goal": GOAL, "backend": "ruckig", "output": "none", "start": {"omega": [0, 0, 30]}}
    assert _answer(api, fast)["status"] in ("infeasible", "limits_too_tight", "solver_failed")


def test_ruckig_result_codes_become_statuses() -> None:
    from types import SimpleNamespace

    from planners.backends.ruckig.results import failed as _failed

    calm = SimpleNamespace(
        current_velocity=[0.0],
        current_acceleration=[0.0],
        max_velocity=[1.0],
        max_acceleration=[1.0],
    )
    assert _failed(-101, calm, {}).status == "limits_too_tight"
    assert _failed(-104, calm, {}).status == "limits_too_tight"
    assert _failed(-110, calm, {}).status == "solver_failed"
    out = _failed(-110, calm, {})
    assert out.message == "ruckig: no time-optimal profile was found for a coordinate (step 1)"
    assert out.details["ruckig_result"] == -110
    moving = SimpleNamespace(**{**calm.__dict__, "current_velocity": [3.0]})
    out = _failed(-110, moving, {})
    assert out.status == "infeasible" and "faster than the joint limits allow" in out.message


LIMIT_VALUES = st.one_of(
    st.sampled_from([1e-300, 1e-30, 1e-9, 1e-3, 0.05, 1.0, 30.0, 1e3, 1e6]),
    st.floats(min_value=1e-300, max_value=1e6, allow_nan=False),
    st.sampled_from([0.0, -1.0, -1e6]),  # refused: 422 naming the joint
)
JOINTS = st.fixed_dictionaries({"coxa": LIMIT_VALUES, "femur": LIMIT_VALUES, "tibia": LIMIT_VALUES})
LIMITS = st.dictionaries(st.sampled_from(["velocity", "acceleration", "jerk", "torque"]), JOINTS)


@settings(max_examples=40)
@given(limits=LIMITS, backend=st.sampled_from(FAST))
def test_any_accepted_limits_give_a_status_or_a_field(api, limits, backend) -> None:
    out = _answer(
        api,
        {
            "goal": GOAL,
            "backend": backend,
            "output": "none",
            "limits": limits,
            "options": {"budget_s": 2.0},
        },
    )
    bad = [k for k, v in limits.items() if min(v.values()) <= 0]
    if bad:
        assert out["status"] == 422 and out["loc"][:2] == ["body", "limits"]


@settings(max_examples=6)
@given(limits=LIMITS)
def test_any_accepted_limits_give_the_optimal_back_end_a_status_or_a_field(api, limits) -> None:
    _answer(
        api,
        {
            "goal": GOAL,
            "backend": "optimal",
            "output": "none",
            "limits": limits,
            "options": {"budget_s": 2.0, "nodes": 12},
        },
    )


def test_the_tiny_limit_answers_are_quick_to_compute(api: TestClient) -> None:
    """A refused plan does not sample its (astronomic) duration: it answers with no trajectory."""
    body = {"goal": GOAL, "limits": {"velocity": tiny(1e-300)}}  # output columns
    out = _answer(api, body)
    assert out["status"] == "limits_too_tight" and "trajectory" not in out
    assert np.isfinite(out["details"]["bounds"]["acceleration"])
