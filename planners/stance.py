"""Stance (which legs support, where their feet are) and static stability (docs/verifier.md).

The static stability margin is the signed horizontal distance from the CoM projection to the
boundary of the support polygon (the convex hull of the support feet projected on the ground
plane): positive inside, negative outside, exact Euclidean distance on both sides.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import FieldError
from .geometry import convex_hull_ccw, edge_lines, signed_margin
from .memo import derived
from .robot import LEG_NAMES, Robot


@dataclass(frozen=True)
class Stance:
    """Support legs and their world foot positions.

    Attributes:
        support: names of the support legs, in canonical leg order (at least 3).
        feet_world: ``(n, 3)`` world positions of those feet, rows in the order of ``support``.
    """

    support: tuple[str, ...]
    feet_world: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        feet = np.array(self.feet_world, dtype=float)
        if feet.shape != (len(self.support), 3):
            raise FieldError(
                ("stance", "feet_world"),
                f"must be shaped ({len(self.support)}, 3) for support {list(self.support)}, "
                f"got {feet.shape}",
            )
        if not np.all(np.isfinite(feet)):
            bad = [self.support[i] for i in np.nonzero(~np.isfinite(feet).all(axis=1))[0]]
            raise FieldError(("stance", "feet_world"), f"non-finite foot position for legs {bad}")
        unknown = [n for n in self.support if n not in LEG_NAMES]
        if unknown:
            raise FieldError(
                ("stance", "support"), f"unknown legs {unknown}; legs are {list(LEG_NAMES)}"
            )
        if len(set(self.support)) != len(self.support):
            raise FieldError(("stance", "support"), f"duplicate legs in {list(self.support)}")
        if len(self.support) < 3:
            raise FieldError(
                ("stance", "support"),
                f"at least 3 support legs are needed, got {list(self.support)}",
            )
        order = np.argsort([LEG_NAMES.index(n) for n in self.support], kind="stable")
        object.__setattr__(self, "support", tuple(self.support[i] for i in order))
        feet = feet[order]
        feet.setflags(write=False)
        object.__setattr__(self, "feet_world", feet)

    @classmethod
    def default(cls, robot: Robot, support: Iterable[str] | None = None) -> Stance:
        """The robot's nominal standing feet for ``support`` (all six legs by default)."""
        names = tuple(LEG_NAMES if support is None else support)
        unknown = [n for n in names if n not in LEG_NAMES]
        if unknown:
            raise FieldError(
                ("stance", "support"), f"unknown legs {unknown}; legs are {list(LEG_NAMES)}"
            )
        idx = [LEG_NAMES.index(n) for n in names]
        # made once per robot and legs: a stance is immutable, and its hull and edges with it
        return derived(robot, ("stance", names), lambda: cls(names, robot.default_feet_world[idx]))

    @cached_property  # a stance is immutable: its derived arrays are computed once
    def leg_index(self) -> np.ndarray:
        """(n,) canonical indices (0..5) of the support legs (read-only)."""
        idx = np.array([LEG_NAMES.index(n) for n in self.support])
        idx.setflags(write=False)
        return idx

    @property
    def n(self) -> int:
        return len(self.support)

    def hull(self) -> np.ndarray:
        """CCW support polygon ``(h, 2)`` on the ground plane (read-only)."""
        return self._hull

    @cached_property
    def _hull(self) -> np.ndarray:
        hull = convex_hull_ccw(self.feet_world[:, :2])
        hull.setflags(write=False)
        return hull

    @cached_property
    def edges(self) -> tuple[tuple[float, float, float], ...] | None:
        """The support polygon's inward edge lines ``(nx, ny, c)`` (:func:`edge_lines`), None
        for a degenerate polygon (fewer than three corners)."""
        hull = self.hull()
        return tuple(edge_lines(hull)) if len(hull) >= 3 else None

    def stability_margin(self, com_world: np.ndarray) -> np.ndarray:
        """Signed margin (m) of CoM positions ``(..., 3)`` in the world frame → ``(...)``."""
        return signed_margin(np.asarray(com_world)[..., :2], self.hull(), self.edges)
