"""The plan response of a 1 kHz trajectory, serialised to JSON by each encoder at hand.

Run: ``python bench/bench_serialise.py``. Case: phantomx, E = (11°, 7°, −7°), output at 1 kHz
(about 460 samples of 18 joints: a body of about 600 kB). The service builds the typed response
(``hexapose_client.models.PlanResponse``, with ``model_construct`` for the trajectory's columns)
and serialises it with pydantic's own ``model_dump_json``. The other encoders (orjson, msgspec,
when installed; the standard library's json always) need the response as Python data first,
``model_dump``, and that step is counted: it is what using them would cost. "dict only" is the
encoder alone on data already dumped (a lower bound no typed response reaches). Issue 22 asks
for the fastest well-kept encoder that earns its place; the table decides it.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from typing import Any

import _common  # first: sets one-thread env before numpy loads
from hexapose_client import models as m

from app.service import planning as service
from app.settings import Settings


def encoders() -> dict[str, Callable[[Any], bytes]]:
    """The encoders importable here, by name: the standard library's always."""
    found: dict[str, Callable[[Any], bytes]] = {
        "json (stdlib)": lambda d: json.dumps(d, separators=(",", ":")).encode()
    }
    for name, attr in (("orjson", "dumps"), ("msgspec", "json.encode")):
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        fn: Any = mod
        for part in attr.split("."):
            fn = getattr(fn, part)
        found[name] = fn
    return found


def main() -> None:
    _common.pin_one_core()
    req = m.PlanRequest.model_validate(
        {"goal": {"euler": [0.19199, 0.12217, -0.12217]}, "options": {"dt": 0.001}}
    )
    resp = service.plan(req, Settings()).response
    body = resp.model_dump_json(exclude_none=True).encode()
    data = resp.model_dump(mode="json", exclude_none=True)
    rows: list[dict[str, Any]] = []

    def row(what: str, fn: Callable[[], bytes]) -> None:
        best = _common.best_of(fn, 30)
        out = fn()
        same = json.loads(out) == json.loads(body)
        rows.append({"encoder": what, "best ms": best * 1e3, "kB": len(out) / 1e3, "same": same})

    row(
        "pydantic model_dump_json (the service's)",
        lambda: resp.model_dump_json(exclude_none=True).encode(),
    )
    for name, enc in encoders().items():
        row(
            f"{name}: model_dump + encode",
            lambda enc=enc: enc(resp.model_dump(mode="json", exclude_none=True)),
        )
        row(f"{name}: dict only", lambda enc=enc: enc(data))
    _common.report("serialise", rows)
    n = len(resp.trajectory.times) if resp.trajectory else 0
    print(f"{n} samples; 'same': the same JSON value as the service's body")


if __name__ == "__main__":
    main()
