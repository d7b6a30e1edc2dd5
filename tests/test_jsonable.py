"""The core's values made JSON-safe for the API (``app.convert.jsonable``)."""

from __future__ import annotations

import json
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.convert import jsonable

_floats = st.floats(allow_nan=True, allow_infinity=True)
_leaves = st.one_of(
    _floats,
    st.integers(-(2**60), 2**60),
    st.booleans(),
    st.none(),
    st.text(max_size=5),
    _floats.map(np.float64),
    st.integers(-1000, 1000).map(np.int64),
    st.booleans().map(np.bool_),
    st.lists(_floats, max_size=4).map(np.array),
    st.binary(max_size=600),
)
_values = st.recursive(
    _leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.lists(inner, max_size=3).map(tuple),
        st.dictionaries(st.one_of(st.text(max_size=3), st.integers(0, 9)), inner, max_size=3),
    ),
    max_leaves=12,
)


def _expected(x):
    """What each value must become, written out case by case."""
    if isinstance(x, dict):
        return {str(k): _expected(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_expected(v) for v in x]
    if isinstance(x, np.ndarray):
        return [_expected(float(v)) for v in x]
    if isinstance(x, bytes):
        return x[:500].decode("utf-8", errors="replace") + ("…" if len(x) > 500 else "")
    if isinstance(x, np.generic):
        return _expected(x.item())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return x


@settings(max_examples=200, deadline=None)
@given(_values)
def test_every_value_becomes_strict_json_with_non_finite_floats_as_null(x) -> None:
    out = jsonable(x)
    assert out == _expected(x)
    json.dumps(out, allow_nan=False)  # strict JSON: no NaN or Infinity left
    for leaf in _walk(out):
        assert type(leaf) in (str, int, float, bool, type(None)), type(leaf)


def _walk(v):
    if isinstance(v, dict):
        for w in v.values():
            yield from _walk(w)
    elif isinstance(v, list):
        for w in v:
            yield from _walk(w)
    else:
        yield v


def test_numpy_scalars_become_python_and_bools_stay_bools() -> None:
    assert jsonable({"a": np.float64("nan"), 1: np.bool_(True), "b": True, "c": 2}) == {
        "a": None,
        "1": True,
        "b": True,
        "c": 2,
    }
    assert type(jsonable(np.int64(3))) is int and type(jsonable(np.float64(0.5))) is float
