"""Servo units: per joint, how its vendor angle (:mod:`planners.vendor`) becomes the integer a
servo takes — DYNAMIXEL-style position ticks or RC-PWM pulse widths — and the servo's range,
checked in those units after rounding.

A command is ``round(centre + calibration + q_vendor / unit)``: ``unit`` is rad per tick (or per
µs; negative where the servo turns the other way), ``centre`` the command at the vendor's zero,
``calibration`` the servo's own offset. Back to radians: ``(command − centre − calibration) ·
unit``, within half a unit of the angle it came from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

from .errors import FieldError

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Servo(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    centre: Finite = Field(description="the command at the vendor's zero")
    calibration: Finite = Field(0.0, description="this servo's offset, in its own units")
    minimum: Finite = Field(description="smallest command the servo takes")
    maximum: Finite = Field(description="largest command the servo takes")

    unit: Finite

    @model_validator(mode="after")
    def _ordered(self) -> _Servo:
        if not self.minimum < self.maximum:
            raise PydanticCustomError(
                "servo_range",
                "minimum ({lo}) must be below maximum ({hi})",
                {"lo": self.minimum, "hi": self.maximum},
            )
        if self.unit == 0:
            raise PydanticCustomError("servo_unit", "unit must be non-zero", {})
        return self


class TickServo(_Servo):
    """Position ticks (DYNAMIXEL style). The default is an AX-12A: 0 … 1023 over 300°, 512 at
    its centre, 0.29° a tick; speed in units of 0.111 rpm up to 1023."""

    kind: Literal["ticks"] = "ticks"
    unit: Finite = Field(
        math.radians(300.0) / 1024, description="rad per tick (negative: turns the other way)"
    )
    centre: Finite = 512.0
    minimum: Finite = 0.0
    maximum: Finite = 1023.0
    velocity_unit: float | None = Field(
        0.111 * 2 * math.pi / 60,
        gt=0,
        description="rad/s per speed unit (None: no speed command)",
    )
    velocity_maximum: float = Field(1023.0, gt=0, description="largest speed command")


class PwmServo(_Servo):
    """An RC servo's pulse width in µs."""

    kind: Literal["pwm"] = "pwm"
    unit: Finite = Field(math.pi / 2000.0, description="rad per µs (negative: turns the other way)")
    centre: Finite = 1500.0
    minimum: Finite = 500.0
    maximum: Finite = 2500.0


Servo = Annotated[TickServo | PwmServo, Field(discriminator="kind")]
UNIT_NAMES = {"ticks": "tick", "pwm": "µs"}


def servo_for(servos: Mapping[str, Servo] | None, joint: str) -> Servo | None:
    """The servo of ``joint`` (``"RF.coxa"``): its own entry, else its joint type's."""
    if not servos:
        return None
    return servos.get(joint) or servos.get(joint.split(".")[1])


def _columns(servos: Mapping[str, Servo], names: Sequence[str]) -> list[Servo]:
    out = []
    for name in names:
        s = servo_for(servos, name)
        if s is None:
            raise FieldError(("robot", "servos"), f"no servo model for joint {name}")
        out.append(s)
    return out


def commands_of(
    q_vendor: np.ndarray, servos: Mapping[str, Servo], names: Sequence[str]
) -> np.ndarray:
    """Vendor angles ``(..., k)`` of the joints ``names`` → servo commands ``(..., k)`` as
    floats before rounding (:func:`np.rint` gives the integers sent). FieldError: a joint has no
    servo."""
    cols = _columns(servos, names)
    offset = np.array([s.centre + s.calibration for s in cols])
    unit = np.array([s.unit for s in cols])
    return offset + np.asarray(q_vendor, float) / unit


def angles_of(
    commands: np.ndarray, servos: Mapping[str, Servo], names: Sequence[str]
) -> np.ndarray:
    """Servo commands ``(..., k)`` → vendor angles, rad (the inverse of :func:`commands_of`)."""
    cols = _columns(servos, names)
    offset = np.array([s.centre + s.calibration for s in cols])
    unit = np.array([s.unit for s in cols])
    return (np.asarray(commands, float) - offset) * unit


def speed_commands(
    qd_vendor: np.ndarray, servos: Mapping[str, Servo], names: Sequence[str]
) -> np.ndarray | None:
    """Speed commands ``(..., k)`` (unsigned, rounded up so the servo is never slower than
    planned), or None unless every joint's servo takes one."""
    cols = _columns(servos, names)
    units = [getattr(s, "velocity_unit", None) for s in cols]
    if any(u is None for u in units):
        return None
    return np.ceil(np.abs(np.asarray(qd_vendor, float)) / np.array(units, dtype=float))


def servo_ranges(servos: Mapping[str, Servo], names: Sequence[str]) -> tuple[np.ndarray, ...]:
    """(minimum, maximum) commands ``(k,)`` each of the joints ``names``."""
    cols = _columns(servos, names)
    return np.array([s.minimum for s in cols]), np.array([s.maximum for s in cols])
