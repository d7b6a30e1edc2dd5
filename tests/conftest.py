from __future__ import annotations

import fcntl
import os
import tempfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# The optimal back-end's node functions run on CasADi's VM in the suite (the numbers are the
# compiled code's: test_codegen compares both): compiling every structure the tests build would
# cost minutes of the two cores. test_codegen turns compiling on in its own cache directory.
os.environ.setdefault("HEXAPOSE_CODEGEN", "off")

from planners import PRESETS, get_preset

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci")


@pytest.fixture(params=sorted(PRESETS))
def robot(request: pytest.FixtureRequest):
    return get_preset(request.param)


@pytest.fixture
def phantomx():
    return get_preset("phantomx")


@pytest.fixture(scope="module")
def tight_ipopt() -> Iterator[None]:
    """The optimal back-end's Ipopt to 1e-12 (its default 1e-8 leaves q about 1e-5 from the
    optimum on the fast solvers' comparison cases): built fresh, gone from the cache after."""
    from planners.backends.optimal import CACHE, solvers

    old = solvers.IPOPT_TOL
    solvers.IPOPT_TOL = 1e-12
    CACHE.clear()
    yield
    solvers.IPOPT_TOL = old
    CACHE.clear()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


# The suite runs on two pytest-xdist workers (pyproject's addopts). A test marked ``alone``
# measures latency against a budget, often on a fresh service whose warm-up must fit in it, so
# it runs with no other test beside it: every test holds a shared lock on ROOM while it runs, an
# ``alone`` test an exclusive one. A test first passes the TURNSTILE, which a waiting ``alone``
# test holds, so that the other worker's stream of tests cannot starve it.
_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID")
_LOCKS = [Path(tempfile.gettempdir()) / f"hexapose-tests-{_RUN}.{n}" for n in ("room", "gate")]
_ROOM, _TURNSTILE = (
    (os.open(p, os.O_RDWR | os.O_CREAT, 0o600) for p in _LOCKS) if _RUN else (-1, -1)
)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None) -> Iterator[None]:
    if _RUN is None:
        return (yield)
    alone = item.get_closest_marker("alone") is not None
    fcntl.flock(_TURNSTILE, fcntl.LOCK_EX)
    fcntl.flock(_ROOM, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
    if not alone:
        fcntl.flock(_TURNSTILE, fcntl.LOCK_UN)
    try:
        return (yield)
    finally:
        fcntl.flock(_ROOM, fcntl.LOCK_UN)
        if alone:
            fcntl.flock(_TURNSTILE, fcntl.LOCK_UN)


def pytest_sessionfinish() -> None:
    for path in _LOCKS if _RUN else []:  # a worker still running keeps its open files
        path.unlink(missing_ok=True)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """xdist reports tests by node id: two items with one id would be counted, and shown, as
    one (pytest 9.2 named schemathesis's per-operation items alike)."""
    twice = sorted(n for n, k in Counter(i.nodeid for i in items).items() if k > 1)
    if twice:
        raise pytest.UsageError(f"tests collected under one node id: {twice}")
