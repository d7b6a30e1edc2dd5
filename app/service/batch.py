"""Small batches of plans and workspace maps on the service (POST /v1/batch), on the same code as
``hexapose sweep`` (planners.sweep); larger ones belong on a cluster, with the CLI."""

from __future__ import annotations

import time
from typing import Any, Literal

from hexapose_client import models as m

from planners import sweep

from ..convert import CapExceededError, RequestError, budget, jsonable
from ..settings import Settings


def batch(req: m.SweepSpec, settings: Settings, spent: float = 0.0) -> m.BatchResponse:
    """Every item's row, in item order, within the request's budget (``options.budget_s``, from
    the request's arrival ``spent`` seconds ago): the items not reached by then are rows with
    status ``budget_exceeded``. The service reads no files: robots are presets."""
    t0 = time.perf_counter() - spent
    if any(r.file is not None for r in req.robots) or req.goals.file is not None:
        where = ["goals", "file"] if req.goals.file is not None else ["robots"]
        raise RequestError(
            where,
            "the service reads no files; send presets and goals inline, or run hexapose sweep",
            None,
        )
    spec = sweep.SweepSpec.model_validate(req.model_dump(by_alias=True))
    n = sweep.count(spec)  # before any item exists
    if n > settings.max_batch_items:
        raise CapExceededError(
            ["goals"],
            f"{n} items exceed the cap max_batch_items = {settings.max_batch_items}; run larger "
            "sweeps with hexapose sweep",
            n,
        )
    try:
        all_items, variants = sweep.items(spec)
    except (KeyError, ValueError) as e:
        raise RequestError(["robots"], str(e), None) from None
    deadline = t0 + budget(spec.options.get("budget_s"), settings)
    rows: list[dict[str, Any]] = []
    status: Literal["ok", "budget_exceeded"] = "ok"
    for b in sweep.batches(spec, all_items, variants):
        if time.perf_counter() >= deadline:
            status = "budget_exceeded"
            rows += [
                {"item_id": it.id, "kind": it.kind, "status": "budget_exceeded"} for it in b.items
            ]
            continue
        rows += sweep.run_batch(b)
    order = {it.id: k for k, it in enumerate(all_items)}
    rows.sort(key=lambda r: order[r["item_id"]])
    return m.BatchResponse(
        status=status,
        items=len(all_items),
        rows=jsonable(rows),
        compute_time_s=time.perf_counter() - t0,
    )
