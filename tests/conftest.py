from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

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


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
