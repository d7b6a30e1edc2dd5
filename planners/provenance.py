"""How an answer was made: the versions of what computed it and a fingerprint of its inputs
(docs/api.md, "Provenance"). Package versions come from the installed metadata, so nothing heavy
is imported to name them."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from .problem import PlanningProblem
from .robot import Robot

PACKAGES = ("hexapose", "numpy", "scipy", "toppra", "ruckig", "casadi")


@cache
def versions() -> dict[str, str]:
    """``{package: version}`` of hexapose and the numeric libraries its back-ends use."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def sha256_json(value: Any) -> str:
    """The SHA-256 of ``value`` as canonical JSON (sorted keys, no spaces)."""
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def robot_sha256(robot: Robot) -> str:
    """The robot's fingerprint: :func:`sha256_json` of its description, computed once per
    robot (it is immutable)."""
    from .memo import derived

    return derived(robot, "sha256", lambda: sha256_json(robot.to_dict()))


def effective_options(problem: PlanningProblem, backend: str) -> dict[str, Any]:
    """The options the back-end ran with: the shared ones and its own, defaults filled in."""
    from .registry import get_backend

    opt = problem.options
    own = opt.of(get_backend(backend).options)
    shared = {
        "path": opt.path,
        "duration": opt.duration,
        "min_duration": opt.min_duration,
        "dt": None if opt.n_points is not None else opt.dt,
        "n_points": opt.n_points,
        "max_samples": opt.max_samples,
    }  # not the budget left: it depends on the queue, and the request has the budget
    return {**shared, **{s.name: getattr(own, s.name) for s in own.specs()}}
