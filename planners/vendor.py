"""Vendor joint space: each joint's zero and direction on the real robot (its URDF, its servos)
against hexapose's convention (docs/conventions.md).

A joint's vendor angle is ``sign · (q − zero)``: ``zero`` is the hexapose angle at the vendor's
zero, ``sign`` +1 where both turn the same way. Rates and torques map by ``sign`` alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field


class JointZero(BaseModel):
    """One joint's vendor zero and direction."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    zero: float = Field(
        0.0, allow_inf_nan=False, description="the hexapose angle at the vendor's zero, rad"
    )
    sign: Literal[1, -1] = Field(1, description="+1: vendor and hexapose angles turn the same way")


def vendor_columns(
    joint_zero: Mapping[str, JointZero] | None, names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """(zero, sign) ``(k,)`` each for the joints ``names`` (``"RF.coxa"``, …); identity where
    the description gives none."""
    zero, sign = np.zeros(len(names)), np.ones(len(names))
    for k, name in enumerate(names):
        jz = (joint_zero or {}).get(name)
        if jz is not None:
            zero[k], sign[k] = jz.zero, jz.sign
    return zero, sign


def to_vendor(
    q: np.ndarray, joint_zero: Mapping[str, JointZero] | None, names: Sequence[str]
) -> np.ndarray:
    """Hexapose angles ``q (..., k)`` of the joints ``names`` → vendor angles, rad."""
    zero, sign = vendor_columns(joint_zero, names)
    return sign * (np.asarray(q, float) - zero)


def from_vendor(
    q_vendor: np.ndarray, joint_zero: Mapping[str, JointZero] | None, names: Sequence[str]
) -> np.ndarray:
    """Vendor angles ``(..., k)`` → hexapose angles, rad (the inverse of :func:`to_vendor`)."""
    zero, sign = vendor_columns(joint_zero, names)
    return zero + sign * np.asarray(q_vendor, float)
