"""Clearance of each leg's links from the body outline (docs/mathematics.md, "Body clearance").

A 3R leg lies in the vertical plane through its coxa axis, so its projection on the body's XY
plane is a segment from the hip along the leg's direction u = (x, y) / r (hip-frame foot point;
hip frames are parallel to the body frame). The coxa covers horizontal distances d ∈ (0, l1]
from the hip; femur and tibia cover d ∈ [d_near, d_far] = [min, max] of (l1, r_knee, r_foot),
with r_knee = l1 + l2 cos θ2 and r_foot = r.

The body is taken as the vertical prism over its outline (a convex polygon in the body XY plane,
through or inside the hip mounts): conservative, since a link passing above or below the plate
is refused too. A leg **fails** clearance when

- its coxa enters the outline itself (the coxa is mounted on it, so only a coxa pointing inwards
  does), or
- a point of femur or tibia comes closer to the outline than ``link_radius`` (the links are
  segments with that radius; the outline is offset by the radius edge by edge, which is the
  mitred, slightly larger offset polygon: the safe side).

Along the ray hip + d u, each inward edge line ``n·P + c ≥ −ρ`` is a half-line in d, so the part
of the ray inside the (offset) polygon is one interval, and the test is an interval overlap:
no trigonometry, vectorised over any leading shape. The grid kernel and IK call the same
function, so their verdicts agree.
"""

from __future__ import annotations

import numpy as np

# overlap shorter than this (m) is contact, not penetration (a hip exactly on the outline)
_TOUCH = 1e-9


def _inside_interval(a: np.ndarray, b: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """[d_in, d_out] of the ray inside ``∩_k {a_k + ρ + d b_k ≥ 0}`` (empty when d_in > d_out);
    ``a, b`` stacked over the edges on the first axis."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        bound = -(a + rho) / b
    d_in = np.max(np.where(b > 0, bound, -np.inf), axis=0)
    d_out = np.min(np.where(b < 0, bound, np.inf), axis=0)
    # parallel to an edge line, on or outside it: never strictly inside
    parallel_out = np.any((b == 0) & (a + rho <= _TOUCH), axis=0)
    return d_in, np.where(parallel_out, -np.inf, d_out)


def clearance_fails(
    ux: np.ndarray,
    uy: np.ndarray,
    d_near: np.ndarray,
    d_far: np.ndarray,
    hip_x: np.ndarray,
    hip_y: np.ndarray,
    edges: list[tuple[float, float, float]],
    radius: float,
    l1: float,
    *,
    by_intervals: bool = False,
) -> np.ndarray:
    """True where a leg hits the body. All arrays broadcast together: ``u`` the unit leg
    direction in the body XY plane, ``d_near, d_far`` the radial extent of femur and tibia (m),
    ``hip_x, hip_y`` the hip mount (m); ``edges`` the outline's inward edge lines (see
    :func:`planners.geometry.edge_lines`). NaN inputs give False (IK flags them already).

    With every hip on or inside every edge line, the ray's interval inside the (offset) outline
    starts at or behind the hip, so an overlap of more than ``_TOUCH`` is a point test: the coxa
    hits where the point at d = ``_TOUCH`` is strictly inside the outline, the femur and tibia
    where the point at d = d_near + ``_TOUCH`` is strictly inside the outline offset by the
    radius — no division; links that start behind the hip pass through it, which lies at least
    the radius inside that outline, so they hit. Where that does not hold (a hip outside an edge
    line; no radius, or ``by_intervals``), the interval overlap itself decides."""
    a = hip_distances(hip_x, hip_y, edges)  # hip-shaped
    if by_intervals or not all(np.all(ak >= 0.0) for ak in a):
        return _by_intervals(ux, uy, d_near, d_far, a, edges, radius, l1)
    shape = np.broadcast_shapes(*(np.shape(v) for v in (ux, uy, d_near, d_far, hip_x, hip_y)))
    d_links = d_near + _TOUCH
    coxa = np.full(shape, l1 > _TOUCH)
    links = np.broadcast_to(d_far - d_near > _TOUCH, shape).copy()
    with np.errstate(invalid="ignore"):
        for ak, (nx, ny, _) in zip(a, edges, strict=True):
            b = nx * ux + ny * uy
            coxa &= _strictly_inside(ak, b, _TOUCH)
            links &= _strictly_inside(ak + radius, b, d_links)
    behind = np.broadcast_to(d_near < 0.0, shape)  # the links reach behind the hip
    fails = coxa | links
    if radius >= _TOUCH:
        # a link through the hip (which lies ≥ radius inside the offset outline) overlaps the
        # outline by more than min(radius, d_far) on its way: a hit
        through = behind & (d_far >= _TOUCH)
        fails |= through
        behind = behind & ~through
    if behind.any():
        ux_b, uy_b, near_b, far_b = (
            np.broadcast_to(v, shape)[behind] for v in (ux, uy, d_near, d_far)
        )
        a_b = [np.broadcast_to(ak, shape)[behind] for ak in a]
        fails[behind] = _by_intervals(ux_b, uy_b, near_b, far_b, a_b, edges, radius, l1)
    return fails & np.isfinite(ux) & np.isfinite(uy)


def hip_distances(
    hip_x: np.ndarray, hip_y: np.ndarray, edges: list[tuple[float, float, float]]
) -> list[np.ndarray]:
    """Each hip's signed distance to each edge line (≥ 0 on the inner side), one hip-shaped
    array per edge."""
    return [nx * hip_x + ny * hip_y + c for nx, ny, c in edges]


def _strictly_inside(a: np.ndarray, b: np.ndarray, d: np.ndarray | float) -> np.ndarray:
    """The point at distance ``d`` along the ray is strictly inside edge line ``a + d b ≥ 0``
    (``a`` the hip's distance to it, ``b`` its normal's component along the ray); an edge
    parallel to the ray within ``_TOUCH`` of the hip counts as outside, as in
    :func:`_inside_interval`."""
    inside = a + d * b > 0.0
    if np.any((a > 0.0) & (a <= _TOUCH)):
        inside &= (b != 0.0) | (a > _TOUCH)
    return inside


def _by_intervals(
    ux: np.ndarray,
    uy: np.ndarray,
    d_near: np.ndarray,
    d_far: np.ndarray,
    a_edges: list[np.ndarray],
    edges: list[tuple[float, float, float]],
    radius: float,
    l1: float,
) -> np.ndarray:
    """:func:`clearance_fails` by the overlap of each link's extent with the ray's interval
    inside the (offset) outline, the general rule for any hip; ``a_edges`` the hip's distance to
    each edge line."""
    shape = np.broadcast_shapes(np.shape(ux), *(np.shape(ak) for ak in a_edges))
    a = np.stack([np.broadcast_to(ak, shape) for ak in a_edges])
    b = np.stack([np.broadcast_to(nx * ux + ny * uy, shape) for nx, ny, _ in edges])
    lo0, hi0 = _inside_interval(a, b, 0.0)
    coxa = np.minimum(hi0, l1) - np.maximum(lo0, 0.0) > _TOUCH
    lo, hi = _inside_interval(a, b, radius)
    links = np.minimum(hi, d_far) - np.maximum(lo, d_near) > _TOUCH
    return (coxa | links) & np.isfinite(ux) & np.isfinite(uy)


def leg_extent(
    r_foot: np.ndarray, c2: np.ndarray, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(d_near, d_far)``: radial extent of femur and tibia from r_foot = r and cos θ2."""
    l1, l2 = float(lengths[0]), float(lengths[1])
    r_knee = l1 + l2 * c2
    return np.minimum(np.minimum(r_knee, r_foot), l1), np.maximum(np.maximum(r_knee, r_foot), l1)


class BodyClearance:
    """The clearance test for a set of legs: hip mounts ``hip_xy (m, 2)`` (body frame), the body
    outline's inward edge lines and the link radius. Foot points are shaped ``(..., m, 3)`` in
    the hip frames (the legs on the last leading axis)."""

    def __init__(
        self, hip_xy: np.ndarray, edges: list[tuple[float, float, float]], radius: float
    ) -> None:
        self.hip_x, self.hip_y = np.asarray(hip_xy[:, 0]), np.asarray(hip_xy[:, 1])
        self.edges, self.radius = edges, radius
        self.edge_rows = np.array(edges, dtype=float).reshape(-1, 3)  # (e, 3) for the kernels
        # each hip's distance to each edge line, (m, e)
        self.hip_edge = (
            np.array(hip_distances(self.hip_x, self.hip_y, edges)).reshape(-1, len(self.hip_x)).T
        )
        for a in (self.hip_x, self.hip_y, self.edge_rows, self.hip_edge):
            a.setflags(write=False)  # a robot keeps its tests (Robot.clearance): shared

    def point_test_applies(self, l1: float) -> bool:
        """The compiled kernels' case (:func:`clearance_fails` by its point test alone): every
        hip on or inside every edge line, and a link radius and coxa length ``l1`` of at least
        the touch tolerance."""
        return bool(np.all(self.hip_edge >= 0.0)) and self.radius >= _TOUCH and l1 >= _TOUCH

    def fails(self, p: np.ndarray, c2: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """``p (..., m, 3)`` hip-frame feet and cos θ2 ``(..., m)`` → ``(..., m)`` bool."""
        x, y = p[..., 0], p[..., 1]
        r = np.sqrt(x * x + y * y)
        with np.errstate(divide="ignore", invalid="ignore"):
            ux, uy = x / r, y / r
        d_near, d_far = leg_extent(r, c2, lengths)
        return clearance_fails(
            ux,
            uy,
            d_near,
            d_far,
            self.hip_x,
            self.hip_y,
            self.edges,
            self.radius,
            float(lengths[0]),
        )
