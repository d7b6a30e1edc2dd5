"""Property-based API tests from the OpenAPI schema: no server error, no schema violation."""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from app.main import create_app
from app.settings import Settings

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


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_operation_conforms(case) -> None:
    # Every other check runs (no 5xx, status codes, content types, response schemas, headers).
    # Schema-valid requests may still be refused with a documented 422 for semantic reasons the
    # schema cannot express (unknown preset, collinear feet, over a cap), so that one is excluded.
    case.call_and_validate(excluded_checks=[positive_data_acceptance])
