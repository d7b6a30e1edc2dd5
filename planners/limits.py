"""Limits a plan must satisfy: the robot's, optionally overridden per request."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .errors import FieldError
from .memo import derived
from .robot import JOINT_NAMES, LEG_NAMES, Robot


@dataclass(frozen=True)
class Limits:
    """All limits in SI units. Per-joint-type arrays are shaped ``(3,)`` (coxa, femur, tibia);
    position limits are per leg, ``(6, 3)``. ``inf`` disables a rate limit.

    ``min_stability_margin`` (default 15 mm): how far inside the support polygon the CoM
    projection must stay. A public PhantomX gait planner uses the same threshold; it covers the
    uncertainty of the model's CoM (estimated mass, legs lumped into the body, servo deflection
    under load), so that a small error does not tip the robot (docs/verifier.md).

    ``friction`` (μ, default the robot's, 0.5): planned foot forces must stay in the cone
    |f_t| ≤ μ f_z (docs/verifier.md).

    ``manipulability_floor`` bounds the normalised manipulability
    ``|det J| / (l2 l3 (l1 + l2 + l3)) = (r / (l1 + l2 + l3)) |sin θ3|`` ∈ [0, 1] from below.
    """

    q_min: np.ndarray = field(repr=False)
    q_max: np.ndarray = field(repr=False)
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    torque: np.ndarray
    tau_stall: np.ndarray
    omega_no_load: np.ndarray
    min_stability_margin: float = 0.015
    manipulability_floor: float = 0.05
    foot_drift_tol: float = 1e-9
    friction: float = 0.5  # μ of the feet on the ground (checked on planned foot forces)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                arr = np.array(v, dtype=float)
                arr.setflags(write=False)
                object.__setattr__(self, f.name, arr)
                if f.name in ("q_min", "q_max"):
                    if not np.all(np.isfinite(arr)):
                        raise FieldError(("limits", f.name), "must be finite")
                    continue
                if arr.shape != (3,):
                    raise FieldError(
                        ("limits", f.name),
                        "needs one value per joint type (coxa, femur, tibia), "
                        f"got shape {arr.shape}",
                    )
                for j, name in enumerate(JOINT_NAMES):
                    if not arr[j] > 0 or math.isnan(arr[j]):
                        raise FieldError(
                            ("limits", f.name, name), f"must be > 0, got {float(arr[j])!r}"
                        )
            elif not math.isfinite(v):
                raise FieldError(("limits", f.name), f"must be finite, got {float(v)!r}")
        if not self.friction > 0:
            raise FieldError(("limits", "friction"), f"must be > 0, got {self.friction!r}")
        bad = np.argwhere(self.q_min >= self.q_max)
        if len(bad):
            i, j = bad[0]
            raise FieldError(
                ("limits", "q_min"),
                f"q_min >= q_max for leg {LEG_NAMES[i]}, joint {JOINT_NAMES[j]} "
                f"({float(self.q_min[i, j]):.4g} rad >= {float(self.q_max[i, j]):.4g} rad)",
            )

    @classmethod
    def from_robot(cls, robot: Robot, **overrides: Any) -> Limits:
        """The robot's limits; keyword overrides replace fields (arrays or scalars). The
        robot's own are made once per robot (limits are immutable)."""

        def own() -> Limits:
            return cls(
                q_min=robot.q_min,
                q_max=robot.q_max,
                velocity=robot.velocity_max,
                acceleration=robot.acceleration_max,
                jerk=robot.jerk_max,
                torque=robot.torque_max,
                tau_stall=robot.tau_stall,
                omega_no_load=robot.omega_no_load,
                friction=robot.friction,
            )

        base = derived(robot, "limits", own)
        return replace(base, **overrides) if overrides else base
