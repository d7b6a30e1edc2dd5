"""Every back-end on motions from 1e-9 rad to near the workspace's edge: an answer that is
verified feasible, never a spurious ``infeasible`` (TOPP-RA's LPs failed for 1e-7–1e-5 rad
motions, whose ṡ² is ~1e13 in σ, before its path coordinate was scaled), and the time-optimal
T never above the quintic's on the same path."""

from __future__ import annotations

import numpy as np
import pytest

from planners import get_preset
from planners.backends.toppra.path import path_scale
from planners.planning import PlanningProblem, plan

PHX = get_preset("phantomx")
DIRECTION = np.array([1.0, -0.7, 0.5])  # rad per unit of size
SIZES = [1e-9, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1, 0.3]  # 0.3: near the edge, 0.6 is out


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("backend", ["quintic", "toppra", "ruckig", "optimal"])
def test_every_size_of_motion_is_planned(backend: str, size: float) -> None:
    res = plan(PlanningProblem.create(PHX, DIRECTION * size), backend)
    assert res.ok, (backend, size, res.status, res.message)
    assert res.report is not None and res.report.feasible


@pytest.mark.parametrize("size", SIZES)
def test_toppra_is_never_slower_than_the_quintic_on_the_same_path(size: float) -> None:
    pr = PlanningProblem.create(PHX, DIRECTION * size)
    t_toppra, t_quintic = plan(pr, "toppra").duration, plan(pr, "quintic").duration
    assert t_toppra is not None and t_quintic is not None
    assert t_toppra <= t_quintic * (1 + 1e-6), (size, t_toppra, t_quintic)


def test_the_path_scale_is_a_power_of_two_that_makes_the_allowed_sd2_about_one() -> None:
    a = np.array([100.0, 50.0, 80.0])
    for peak in [1e-9, 1e-6, 1e-3, 0.5, 3.0]:
        d1 = np.array([[peak, -peak / 2], [0.0, peak / 3]])
        k = path_scale(d1, a)
        assert np.log2(k) == round(np.log2(k))  # s / k is exactly σ
        assert 0.5 <= a.max() * k**2 / peak <= 2.0  # ṡ² ~ a k² / D within a factor of two
    assert path_scale(np.zeros((3, 2)), a) == 1.0
    assert path_scale(np.ones((3, 2)), np.full(3, np.inf)) == 1.0
