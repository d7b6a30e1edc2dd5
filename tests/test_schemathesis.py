"""Property-based API tests from the OpenAPI schema: no server error, no schema violation."""

from __future__ import annotations

import random
from collections import Counter

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import GenerationMode
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import positive_data_acceptance

from app.main import create_app
from app.settings import Settings
from planners.planning import backend_names

# small caps keep generated grids and plans quick; they are part of the contract under test
APP = create_app(
    Settings(
        compute="thread",
        max_grid_points=20_000,
        max_samples=20_000,
        max_budget_s=2.0,
        default_budget_s=1.0,
    )
)
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


# Operations whose schema-valid requests can still be refused with a documented 422 for reasons
# a JSON schema cannot express (docs/api.md, "Contract"): an inline robot whose standing pose is
# out of reach, collinear feet, q_min >= q_max, over a cap, png_yaw_index >= grid.yaw.num.
SEMANTIC_422 = {
    "POST /v1/plan",
    "POST /v1/plan/compare",
    "POST /v1/simulate",  # a plan request: the same refusals
    "POST /v1/workspace",
    "POST /v1/workspace/ranges",
    "POST /v1/kinematics/fk",
    "POST /v1/kinematics/ik",
    "POST /v1/pose/estimate",
    "POST /v1/robots/import",  # text that is not a URDF of a hexapod
    "POST /v1/batch",  # files named in it (the service reads none), over max_batch_items
}


BACKENDS = backend_names()
CASES: Counter[str] = Counter()


def _reach_every_backend(case) -> None:
    """The schema's ``backend`` is any well-formed name; send a registered one in most cases so
    that every back-end is reached (keeping optimal's nodes small: its first NLP build of a
    structure is not bounded by the budget yet)."""
    body = case.body
    if not isinstance(body, dict):
        return
    if getattr(getattr(case.meta, "generation", None), "mode", None) != GenerationMode.POSITIVE:
        return  # a negative case must stay invalid where it was made so
    rng = random.Random(repr(body))
    if "backend" in body and rng.random() < 0.8:
        body["backend"] = rng.choice(BACKENDS)
    if isinstance(body.get("backends"), list) and body["backends"] and rng.random() < 0.8:
        body["backends"] = rng.sample(BACKENDS, k=min(len(body["backends"]), len(BACKENDS)))
    names = [body.get("backend")] + list(body.get("backends") or [])
    if "optimal" in names and isinstance(body.get("options"), dict):
        nodes = body["options"].get("nodes")
        if isinstance(nodes, int) and not isinstance(nodes, bool):
            body["options"]["nodes"] = min(nodes, 12)
    for name in names:
        if name in BACKENDS:
            CASES[name] += 1


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_operation_conforms(case) -> None:
    # Every check runs (no 5xx, status codes, content types, response schemas, headers, and
    # positive data accepted) except positive_data_acceptance on the operations listed above.
    op = f"{case.method.upper()} {case.path}"
    if op in ("POST /v1/plan", "POST /v1/plan/compare", "POST /v1/simulate"):
        _reach_every_backend(case)
    CASES["total"] += 1
    excluded = [positive_data_acceptance] if op in SEMANTIC_422 else []
    response = case.call()
    if _overloaded(response):  # the documented answer, not a server error: every other check runs
        excluded.append(not_a_server_error)
    case.validate_response(response, excluded_checks=excluded)


def _overloaded(response) -> bool:
    """A lane's queue outlasted the request's budget (a heavy request behind another one still
    holding its thread; the budgets here are 1 s): 503 with Retry-After and the lane named
    (docs/api.md, "Errors"). Any other 5xx stays a failure."""
    detail = response.json().get("detail", "") if response.status_code == 503 else ""
    return (
        response.status_code == 503
        and "retry-after" in response.headers
        and isinstance(detail, str)
        and "lane" in detail
    )


def test_every_backend_was_reached() -> None:
    """Runs after the generated cases (same module, defined after them)."""
    print(f"schemathesis cases: {dict(CASES)}")
    assert CASES["total"] > 0
    assert all(CASES[name] > 0 for name in BACKENDS), dict(CASES)
