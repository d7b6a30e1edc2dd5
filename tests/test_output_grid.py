"""Exact output control: ``options.n_points`` (the controller wants N points) or ``dt``; either
way the timestamps start at 0, increase strictly and end exactly at T, on every back-end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planners import get_preset
from planners.errors import FieldError
from planners.planning import PlanningProblem, output_grid, output_sample_count, plan

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
BACKENDS = ["quintic", "toppra", "ruckig", "auto", "optimal"]


def _times(backend: str, **options) -> tuple[np.ndarray, float]:
    extra = {"nodes": 10} if backend == "optimal" else {}
    res = plan(PlanningProblem.create(PHX, G, **options, **extra), backend)
    assert res.ok and res.trajectory is not None, (backend, res.message)
    assert res.duration is not None
    return res.trajectory.t, res.duration


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("n", [2, 3, 101, 1000])
def test_n_points_gives_exactly_n_samples_ending_at_T(backend: str, n: int) -> None:
    t, T = _times(backend, n_points=n)
    assert len(t) == n
    assert t[0] == 0.0 and t[-1] == T  # exactly, not within a tolerance
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t), T / (n - 1), rtol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("dt", [0.01, 0.0137, 1.0])
def test_dt_gives_a_period_at_most_dt_ending_at_T(backend: str, dt: float) -> None:
    t, T = _times(backend, dt=dt)
    assert t[0] == 0.0 and t[-1] == T
    steps = np.diff(t)
    assert np.all(steps > 0) and steps.max() <= dt * (1 + 1e-12)
    assert len(t) == output_sample_count(T, dt)
    assert (len(t) - 2) * dt < T  # one sample fewer would break the period


def test_a_fixed_duration_with_n_points() -> None:
    t, T = _times("quintic", n_points=5, duration=2.0)
    assert T == 2.0 and t.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]


@pytest.mark.parametrize("bad", [1, 0, -3, 2.5, 10**7])
def test_a_bad_n_points_is_named(bad) -> None:
    with pytest.raises(FieldError) as e:
        PlanningProblem.create(PHX, G, n_points=bad)
    assert e.value.loc == ("options", "n_points")
    assert str(bad) in e.value.msg


def test_the_grid_function_itself() -> None:
    assert output_grid(1.0, 0.3).tolist() == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])
    assert output_grid(1.0, 0.3, n_points=3).tolist() == [0.0, 0.5, 1.0]
    assert output_sample_count(1.0, 0.25) == 5 and output_sample_count(1.0, 0.3, 7) == 7


def test_the_api_and_the_cli_take_n_points() -> None:
    from fastapi.testclient import TestClient
    from typer.testing import CliRunner

    from app.cli import cli
    from app.main import create_app
    from app.settings import Settings

    goal = {"euler": G.tolist()}
    with TestClient(create_app(Settings(compute="thread"))) as api:
        r = api.post("/v1/plan", json={"goal": goal, "options": {"n_points": 9}})
        assert r.status_code == 200, r.text
        times = r.json()["trajectory"]["times"]
        assert len(times) == 9 and times[-1] == r.json()["details"]["T"]
        assert r.json()["details"]["n_points"] == 9
        r = api.post("/v1/plan", json={"goal": goal, "options": {"n_points": 9, "dt": 0.02}})
        assert r.status_code == 422 and "not both" in r.text
        r = api.post("/v1/plan", json={"goal": goal, "options": {"n_points": 1}})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "n_points"
    out = CliRunner().invoke(cli, ["plan", "--yaw", "3", "--n-points", "4", "--json"])
    assert out.exit_code == 0, out.output
    assert json.loads(out.output)["details"]["n_points"] == 4


@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig", "auto"])
@pytest.mark.parametrize("T", [0.5, 0.7, 1.3])
def test_a_fixed_duration_ends_exactly_at_it(backend: str, T: float) -> None:
    t, duration = _times(backend, duration=T)
    assert duration == T and t[-1] == T


@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig"])
def test_an_output_on_the_verifiers_grid_is_the_verified_samples(backend: str) -> None:
    """At 1 kHz a smooth motion over 0.2 s has the verifier's grid: the samples returned are the
    ones verified (mapped once). TOPP-RA's verifier grid is denser (≥ 4 samples per constant-
    acceleration piece), so its output is mapped on its own. Either way the output equals the
    motion sampled afresh on the output grid."""
    res = plan(PlanningProblem.create(PHX, G, dt=0.001), backend)
    assert res.ok and res.trajectory is not None and res.motion is not None, res.message
    assert res.duration is not None and res.duration > 0.2
    t = output_grid(res.duration, 0.001)
    assert res.trajectory.n == len(t)
    verified = res.details["verified_on"]["samples"]
    assert verified == len(t) if backend != "toppra" else verified > len(t)
    again = res.motion(t)
    for name in ("t", "q", "qd", "qdd", "euler", "position"):
        np.testing.assert_array_equal(getattr(res.trajectory, name), getattr(again, name))
