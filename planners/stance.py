"""Stance (which legs support, where their feet are) and static stability (docs/verifier.md).

The static stability margin is the signed horizontal distance from the CoM projection to the
boundary of the support polygon (the convex hull of the support feet projected on the ground
plane): positive inside, negative outside, exact Euclidean distance on both sides.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from .robot import LEG_NAMES, Robot


def convex_hull_ccw(points_xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain). ``(n, 2)`` → ``(h, 2)``.

    Collinear points on edges are dropped. Degenerate inputs give h < 3 (a segment or a point).
    """
    pts = sorted(map(tuple, np.asarray(points_xy, dtype=float)))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 1e-15:
            lower.pop()
        lower.append(pt)
    upper: list[tuple[float, ...]] = []
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 1e-15:
            upper.pop()
        upper.append(pt)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def edge_lines(hull_ccw: np.ndarray) -> list[tuple[float, float, float]]:
    """Inward unit normals and offsets ``(nx, ny, c)`` of a CCW polygon's edges (h ≥ 3): the
    signed distance of (x, y) to edge k's line is ``x nx + y ny + c``."""
    edge = np.roll(hull_ccw, -1, axis=0) - hull_ccw
    length = np.linalg.norm(edge, axis=1)
    nx, ny = -edge[:, 1] / length, edge[:, 0] / length
    c = -(nx * hull_ccw[:, 0] + ny * hull_ccw[:, 1])
    return [(float(a), float(b), float(d)) for a, b, d in zip(nx, ny, c, strict=True)]


def inside_distance(
    x: np.ndarray, y: np.ndarray, edges: list[tuple[float, float, float]]
) -> np.ndarray:
    """Smallest signed distance to the edge lines: the exact margin wherever it is ≥ 0."""
    nx, ny, c = edges[0]
    d = x * nx + y * ny + c
    for nx, ny, c in edges[1:]:
        np.minimum(d, x * nx + y * ny + c, out=d)
    return d


def signed_margin(points_xy: np.ndarray, hull_ccw: np.ndarray) -> np.ndarray:
    """Signed distance of ``points_xy (..., 2)`` to a CCW convex polygon ``(h, 2)`` → ``(...)``.

    Inside: the smallest distance to an edge line (exact for convex polygons). Outside, or for a
    degenerate polygon (h < 3): minus the distance to the nearest boundary segment (computed only
    for those points).
    """
    P = np.asarray(points_xy, dtype=float)
    shape = P.shape[:-1]
    P = P.reshape(-1, 2)
    a = hull_ccw
    h = len(a)
    edge = (np.roll(a, -1, axis=0) - a) if h > 1 else np.zeros_like(a)
    out = np.empty(len(P))
    if h >= 3:
        out[:] = inside_distance(P[:, 0], P[:, 1], edge_lines(a))
        outside = out < 0.0
    else:
        outside = np.ones(len(P), dtype=bool)
    if outside.any():
        Q = P[outside]
        rel = Q[:, None, :] - a  # (k, h, 2)
        len2 = np.sum(edge * edge, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip(np.einsum("khd,hd->kh", rel, edge) / len2, 0.0, 1.0)
        t = np.nan_to_num(t)
        out[outside] = -np.linalg.norm(rel - t[..., None] * edge, axis=-1).min(axis=-1)
    return out.reshape(shape)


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
            raise ValueError(
                f"stance.feet_world must be shaped ({len(self.support)}, 3) for support "
                f"{list(self.support)}, got {feet.shape}"
            )
        if not np.all(np.isfinite(feet)):
            bad = [self.support[i] for i in np.nonzero(~np.isfinite(feet).all(axis=1))[0]]
            raise ValueError(f"stance.feet_world: non-finite foot position for legs {bad}")
        unknown = [n for n in self.support if n not in LEG_NAMES]
        if unknown:
            raise ValueError(f"stance.support: unknown legs {unknown}; legs are {list(LEG_NAMES)}")
        if len(set(self.support)) != len(self.support):
            raise ValueError(f"stance.support: duplicate legs in {list(self.support)}")
        if len(self.support) < 3:
            raise ValueError(
                f"stance.support: at least 3 support legs are needed, got {list(self.support)}"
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
            raise ValueError(f"stance.support: unknown legs {unknown}; legs are {list(LEG_NAMES)}")
        idx = [LEG_NAMES.index(n) for n in names]
        return cls(names, robot.default_feet_world[idx])

    @property
    def leg_index(self) -> np.ndarray:
        """(n,) canonical indices (0..5) of the support legs."""
        return np.array([LEG_NAMES.index(n) for n in self.support])

    @property
    def n(self) -> int:
        return len(self.support)

    def hull(self) -> np.ndarray:
        """CCW support polygon ``(h, 2)`` on the ground plane."""
        return convex_hull_ccw(self.feet_world[:, :2])

    def stability_margin(self, com_world: np.ndarray) -> np.ndarray:
        """Signed margin (m) of CoM positions ``(..., 3)`` in the world frame → ``(...)``."""
        return signed_margin(np.asarray(com_world)[..., :2], self.hull())
