"""Plane geometry of support polygons: convex hull, edge lines, signed distance to a polygon.

Pure functions on arrays, shared by the stance (static stability margin), the robot model (its
body outline) and the workspace kernel; they import nothing of the project.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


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
    x: np.ndarray, y: np.ndarray, edges: Sequence[tuple[float, float, float]]
) -> np.ndarray:
    """Smallest signed distance to the edge lines: the exact margin wherever it is ≥ 0."""
    nx, ny, c = edges[0]
    d = x * nx + y * ny + c
    for nx, ny, c in edges[1:]:
        np.minimum(d, x * nx + y * ny + c, out=d)
    return d


def signed_margin(
    points_xy: np.ndarray,
    hull_ccw: np.ndarray,
    edges: Sequence[tuple[float, float, float]] | None = None,
) -> np.ndarray:
    """Signed distance of ``points_xy (..., 2)`` to a CCW convex polygon ``(h, 2)`` → ``(...)``;
    ``edges``: its :func:`edge_lines`, where the caller has them.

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
        out[:] = inside_distance(P[:, 0], P[:, 1], edge_lines(a) if edges is None else edges)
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
