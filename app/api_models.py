"""The request models the service validates, derived from the back-ends' option declarations.

``PlanOptions`` is the SDK's :class:`~hexapose_client.models.PlanOptionsBase` (the options every
back-end shares) plus one field per option that a registered back-end declares
(:func:`planners.planning.option_specs`), with its default, bounds, choices and help. The
OpenAPI schema, and so the SDK's static ``PlanOptions`` (checked equal by a test), follow from
that one declaration; a back-end registered before :func:`app.main.create_app` brings its
options into the schema without any other module being edited.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from hexapose_client import models as m
from pydantic import Field, create_model

from planners.options import OptionSpec
from planners.planning import option_specs


@dataclass(frozen=True)
class ApiModels:
    PlanOptions: type[m.PlanOptionsBase]
    PlanRequest: type[m.PlanRequest]
    CompareRequest: type[m.CompareRequest]
    SimulateRequest: type[m.SimulateRequest]


def _field(spec: OptionSpec) -> tuple[Any, Any]:
    base: Any
    if spec.kind == "choice":
        base = Literal[spec.choices]
    else:
        base = {"float": float, "int": int, "bool": bool}[spec.kind]
    annotation = base | None if spec.nullable else base
    return annotation, Field(spec.default, ge=spec.ge, le=spec.le, description=spec.help)


def build_models() -> ApiModels:
    """The request models for the back-ends registered now."""
    fields = {name: _field(spec) for name, (spec, _) in option_specs().items()}
    options = create_model(  # type: ignore[call-overload]
        "PlanOptions",
        __base__=m.PlanOptionsBase,
        __doc__=m.PlanOptions.__doc__,
        __module__=m.__name__,
        **fields,
    )
    opt_field = (options, Field(default_factory=options))
    plan = create_model(
        "PlanRequest", __base__=m.PlanRequest, __module__=m.__name__, options=opt_field
    )
    compare = create_model(
        "CompareRequest", __base__=m.CompareRequest, __module__=m.__name__, options=opt_field
    )
    simulate = create_model(
        "SimulateRequest", __base__=m.SimulateRequest, __module__=m.__name__, options=opt_field
    )
    return ApiModels(options, plan, compare, simulate)
