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


# Operations whose schema-valid requests can still be refused with a documented 422 for reasons
# a JSON schema cannot express (docs/api.md, "Contract"): an inline robot whose standing pose is
# out of reach, collinear feet, q_min >= q_max, over a cap, png_yaw_index >= grid.yaw.num.
SEMANTIC_422 = {
    "POST /v1/plan",
    "POST /v1/plan/compare",
    "POST /v1/workspace",
    "POST /v1/kinematics/fk",
    "POST /v1/kinematics/ik",
    "POST /v1/pose/estimate",
}


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_every_operation_conforms(case) -> None:
    # Every check runs (no 5xx, status codes, content types, response schemas, headers, and
    # positive data accepted) except positive_data_acceptance on the operations listed above.
    op = f"{case.method.upper()} {case.path}"
    excluded = [positive_data_acceptance] if op in SEMANTIC_422 else []
    case.call_and_validate(excluded_checks=excluded)
