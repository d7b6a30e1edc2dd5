"""Request examples for the OpenAPI document: "Try it out → Execute" in /docs answers 200 with
each one (tested in headless Chromium). Values in SI units and radians."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import Body

_Q = {"coxa": 0.0, "femur": 0.6975, "tibia": -2.1312}  # a leg of phantomx standing


def _ex(summary: str, value: dict[str, Any]) -> dict[str, Any]:
    return {"summary": summary, "value": value}


PLAN = {
    "tilt": _ex(
        "tilt the body (minimal T), report only",
        {"goal": {"euler": [0.05, 0.07, -0.1]}, "output": "none"},
    ),
    "columns": _ex(
        "tilt and lift, trajectory as columns at 20 ms",
        {"goal": {"euler": [0.0, 0.05, 0.0], "position": [0.0, 0.0, 0.1]}, "options": {"dt": 0.02}},
    ),
    "n_points": _ex(
        "exactly 50 samples for a controller, the last at T",
        {"goal": {"euler": [0.05, 0.07, -0.1]}, "options": {"n_points": 50}},
    ),
    "auto": _ex(
        "the auto portfolio: the first verified plan, every attempt in details",
        {"goal": {"euler": [0.05, 0.07, -0.1]}, "backend": "auto", "output": "none"},
    ),
    "infeasible": _ex(
        "too far: 200 with status infeasible and the cause", {"goal": {"euler": [0.0, 0.7, 0.0]}}
    ),
    "closest": _ex(
        "too far, so plan to the closest feasible pose of the motion",
        {"goal": {"euler": [0.0, 0.7, 0.0]}, "options": {"on_infeasible": "closest"}},
    ),
}
COMPARE = {
    "default": _ex("the default back-ends on one tilt", {"goal": {"euler": [0.05, 0.07, -0.1]}}),
}
WORKSPACE = {
    "slice": _ex(
        "θ–φ slice at level yaw, with a PNG",
        {
            "grid": {
                "pitch": {"min": -0.3, "max": 0.3, "num": 31},
                "roll": {"min": -0.3, "max": 0.3, "num": 31},
            },
            "png": True,
        },
    ),
}
RANGES = {
    "standing": _ex("each axis's interval from the standing pose", {}),
    "tilted_four_legs": _ex(
        "four support legs, body tilted and lowered",
        {
            "stance": {"support": ["RF", "RR", "LR", "LF"]},
            "pose": {"position": [0.0, 0.0, 0.1], "euler": [0.0, 0.1, -0.05]},
        },
    ),
    "infeasible": _ex(
        "a pose outside the workspace: its failures, no intervals",
        {"pose": {"euler": [0.0, 0.6, 0.0]}},
    ),
}
SIMULATE = {
    "quintic": _ex(
        "the quintic plan replayed on the physics model",
        {"goal": {"euler": [0.05, 0.1, -0.12]}},
    ),
    "step": _ex(
        "the step baseline at the same goal: jerk, slip, saturation",
        {"goal": {"euler": [0.05, 0.1, -0.12]}, "backend": "step", "options": {"duration": 0.4}},
    ),
}
ROBOT_IMPORT = {
    "phantomx": _ex(
        "the public PhantomX URDF (no foot link: its foot 133 mm down the tibia link's y axis)",
        {
            "urdf": (Path(__file__).parent / "data" / "phantomx.urdf").read_text(),
            "foot": [0.0, 0.133, 0.0],
        },
    ),
}
FK = {
    "one_leg": _ex(
        "RF at its standing angles, feet also in the world",
        {"q": {"RF": {**_Q, "coxa": 0.7854}}, "pose": {"euler": [0, 0, 0]}},
    ),
}
IK = {
    "foot": _ex("a foot point in RF's hip frame", {"feet_hip": {"RF": [0.12, 0.0, -0.09]}}),
    "pose": _ex("every support leg at a body pose", {"pose": {"euler": [0.03, 0.04, -0.05]}}),
}
POSE_ESTIMATE = {
    "standing": _ex(
        "four measured legs of phantomx standing level",
        {
            "q": {"RF": {**_Q, "coxa": 0.7854}, "RM": _Q, "LM": _Q, "LF": {**_Q, "coxa": 0.7854}},
            "feet_world": {
                "RF": [0.1449, 0.2049, 0.0],
                "RM": [0.22, 0.0, 0.0],
                "LM": [-0.22, 0.0, 0.0],
                "LF": [-0.1449, 0.2049, 0.0],
            },
        },
    ),
}


def body(examples: dict[str, dict[str, Any]]) -> Any:
    """``Body(...)`` carrying ``examples`` into the operation's request body."""
    return Body(openapi_examples=examples)  # type: ignore[arg-type]
