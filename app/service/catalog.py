"""What the service offers: robot presets and planning back-ends (with their options)."""

from __future__ import annotations

from typing import Any

from hexapose_client import models as m

from planners import PRESETS, get_preset
from planners.planning import get_backend, list_backends

from ..convert import NotFoundError, RequestError, jsonable


def robots() -> list[m.RobotSummary]:
    """The built-in robot presets."""
    out = []
    for name in sorted(PRESETS):
        r = get_preset(name)
        out.append(m.RobotSummary(name=name, description=r.description, mass_kg=r.mass))
    return out


def robot_description(name: str) -> dict[str, Any]:
    """A preset's full description (usable as ``robot`` in any request), with its sources."""
    if name not in PRESETS:
        raise NotFoundError(f"unknown robot {name!r}; presets are {sorted(PRESETS)}")
    return get_preset(name).to_dict()


def import_robot(req: m.RobotImportRequest) -> m.RobotImportResponse:
    """A robot description from a URDF (:func:`planners.urdf.import_urdf`): what it found,
    and what it assumed."""
    from planners.errors import FieldError
    from planners.urdf import import_urdf

    hints = req.model_dump(exclude={"urdf"}, exclude_none=True)
    if not req.urdf.lstrip().startswith("<"):  # the core would read it as a file name
        raise RequestError(["urdf"], "not URDF text (<robot …>); the service reads no files", None)
    try:
        res = import_urdf(req.urdf, **hints)
    except FieldError as e:
        field = e.loc[0]
        raise RequestError([field], e.msg, None if field == "urdf" else hints.get(field)) from None
    return m.RobotImportResponse(
        robot=res.robot.to_dict(),
        body_link=res.body_link,
        legs=res.legs,  # type: ignore[arg-type]
        body_rotation=res.body_rotation.tolist(),
        warnings=res.warnings,
    )


def backends() -> list[m.BackendInfo]:
    """Registered planning back-ends, what each supports and its own options."""
    out = []
    for i in list_backends():
        specs = get_backend(i.name).options.specs()
        out.append(
            m.BackendInfo(
                name=i.name,
                summary=i.summary,
                baseline=i.baseline,
                fixed_duration=i.fixed_duration,
                minimal_duration=i.minimal_duration,
                moving_start=i.moving_start,
                paths=list(i.paths),
                jerk_limits=i.jerk_limits,
                heavy=i.heavy,
                options=[
                    m.OptionInfo.model_validate(
                        jsonable({**s.__dict__, "choices": list(s.choices)})
                    )
                    for s in specs
                ],
            )
        )
    return out
