"""The quintic's compiled duration bounds against their numpy form: the same T per limit and the
same joint and instant, on random series (peaks inside and at the ends, flat and negative
curvature) and on real paths with every limit class on; and the numpy form where the kernel
does not apply."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.backends.kit import straight_path
from planners.backends.quintic import minimum_duration
from planners.backends.quintic_bounds import PathSeries, _kernel_applies, duration_peaks
from planners.errors import FieldError
from planners.limits import Limits
from planners.planning import PlanningProblem

PHX, MK4 = get_preset("phantomx"), get_preset("pxmark4")


def _limits(**changes) -> Limits:
    lim = Limits.from_robot(PHX)
    base = dict(
        velocity=np.array([4.0, 5.0, 6.0]),
        acceleration=np.array([40.0, 50.0, 60.0]),
        jerk=np.array([900.0, 800.0, 700.0]),
        torque=np.array([1.2, 1.5, 1.1]),
        tau_stall=np.array([1.4, 1.6, 1.3]),
        omega_no_load=np.array([6.0, 7.0, 5.5]),
    )
    return replace(lim, **{**base, **changes})


def _same(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for name in a:
        (Ta, at_a), (Tb, at_b) = a[name], b[name]
        assert Ta == pytest.approx(Tb, rel=1e-12, abs=1e-15), name
        assert at_a == at_b, name


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(3, 60), m=st.integers(1, 6))
def test_both_forms_give_the_same_bounds_on_random_series(seed: int, k: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    d1, d2, d3 = (rng.normal(0.0, 1.0, (k, m, 3)) for _ in range(3))
    tau0 = rng.uniform(-1.0, 1.0, (k, m, 3))  # within the torque caps: the roots exist
    tau2 = rng.normal(0.0, 0.5, (k, m, 3))
    if seed % 3 == 0:  # a peak at an end sample: no refinement there
        d1[0] += 10.0
    s = tuple(rng.uniform(0.0, 2.0, k) for _ in range(3))
    if seed % 5 == 0:  # ties over the samples and the joints: the first maximum wins in both
        d1[:], s = 1.0, (np.ones(k), s[1], s[2])
    lim = _limits()
    p = PathSeries(d1, d2, d3, tau0, tau2, s)
    fast, ref = duration_peaks(p, lim), duration_peaks(p, lim, engine="numpy")
    assert set(fast) == {"velocity", "acceleration", "jerk", "torque", "torque_speed"}
    _same(fast, ref)


@pytest.mark.parametrize(
    ("robot", "support", "goal", "changes"),
    [
        (PHX, None, [0.05, 0.03, -0.04], {}),
        (PHX, None, [0.19, 0.12, -0.12], {"jerk": np.full(3, 400.0)}),
        (PHX, ("RF", "RR", "LM"), [0.04, -0.03, 0.05], {"torque": np.full(3, 0.9)}),
        (MK4, None, [-0.08, 0.06, 0.05], {"omega_no_load": np.full(3, 2.0)}),
    ],
)
def test_both_forms_give_the_same_minimum_duration(robot, support, goal, changes) -> None:
    """On real paths, the binding limit among them (a jerk limit, a tight torque, a low
    no-load speed): the same T, binding limit, joint and instant."""
    stance = Stance.default(robot, support)
    limits = replace(Limits.from_robot(robot), **changes)
    pr = PlanningProblem.create(robot, np.array(goal), stance=stance, limits=limits)
    path = straight_path(pr)
    fast, ref = minimum_duration(pr, path), minimum_duration(pr, path, engine="numpy")
    assert fast.keys() == ref.keys() and fast["binding"] == ref["binding"]
    for key in ("velocity", "acceleration", "jerk", "torque", "torque_speed", "T_min"):
        if key in ref:
            assert fast[key] == pytest.approx(ref[key], rel=1e-12), key
    assert np.isfinite(ref["T_min"]) and ref["T_min"] > 0


def test_the_numpy_form_runs_where_the_kernel_does_not_apply() -> None:
    """A NaN sample or a torque limit missing on one joint: the numpy form decides (and gives
    its own answer); an unknown engine is named."""
    k, m = 11, 2
    rng = np.random.default_rng(4)
    d1, d2 = rng.normal(size=(k, m, 3)), rng.normal(size=(k, m, 3))
    tau0, tau2 = rng.uniform(-0.5, 0.5, (k, m, 3)), rng.normal(size=(k, m, 3))
    s = (np.ones(k), np.ones(k), np.ones(k))
    on = dict.fromkeys(("velocity", "acceleration", "torque", "torque_speed"), True)
    on["jerk"] = False
    p = PathSeries(d1, d2, None, tau0, tau2, s)
    assert _kernel_applies(p, _limits(), on)
    d1_nan = d1.copy()
    d1_nan[3, 1, 2] = np.nan
    assert not _kernel_applies(replace(p, d1=d1_nan), _limits(), on)
    partial = _limits(torque=np.array([1.2, np.inf, 1.1]))
    assert not _kernel_applies(p, partial, on)
    _same(duration_peaks(p, partial), duration_peaks(p, partial, engine="numpy"))
    with pytest.raises(FieldError, match="engine"):
        duration_peaks(p, _limits(), engine="numba")
