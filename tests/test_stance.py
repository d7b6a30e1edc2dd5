from __future__ import annotations

import numpy as np
import pytest

from planners import Stance
from planners.geometry import convex_hull_ccw, signed_margin

SQUARE = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.0, 1.0), 1.0),  # centre of a 2 × 2 square
        ((0.5, 1.0), 0.5),
        ((1.0, 1.9), 0.1),
        ((3.0, 1.0), -1.0),  # outside, facing an edge
        ((3.0, 3.0), -np.sqrt(2.0)),  # outside, nearest a corner
        ((2.0, 1.0), 0.0),
    ],
)
def test_margin_on_square(point, expected) -> None:
    hull = convex_hull_ccw(SQUARE[[2, 0, 3, 1]])
    assert signed_margin(np.array(point), hull) == pytest.approx(expected, abs=1e-15)


def test_margin_on_triangle_incircle() -> None:
    # 3-4-5 right triangle: inradius (3 + 4 − 5) / 2 = 1 at (1, 1)
    tri = convex_hull_ccw(np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]))
    assert signed_margin(np.array([1.0, 1.0]), tri) == pytest.approx(1.0)


def test_margin_is_vectorised_and_hull_drops_interior_points(rng) -> None:
    pts = np.vstack([SQUARE, [[1.0, 1.0], [1.0, 0.0]]])  # interior and edge points
    hull = convex_hull_ccw(pts)
    assert len(hull) == 4
    q = rng.uniform(-1, 3, size=(7, 5, 2))
    m = signed_margin(q, hull)
    assert m.shape == (7, 5)
    for idx in np.ndindex(7, 5):
        assert m[idx] == pytest.approx(float(signed_margin(q[idx], hull)))


def test_degenerate_polygon_is_never_stable() -> None:
    hull = convex_hull_ccw(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))
    assert len(hull) == 2
    assert signed_margin(np.array([1.0, 0.0]), hull) == pytest.approx(0.0)
    assert signed_margin(np.array([1.0, 0.5]), hull) == pytest.approx(-0.5)


def test_default_stance_and_tripod(phantomx) -> None:
    six = Stance.default(phantomx)
    tri = Stance.default(phantomx, ("LM", "RF", "RR"))
    assert tri.support == ("RF", "RR", "LM")  # canonical order
    com = phantomx.default_body_position
    assert six.stability_margin(com) > tri.stability_margin(com) > 0
    # shifting the CoM towards the uncovered left-front corner reduces the tripod margin
    assert tri.stability_margin(com + [-0.05, 0.05, 0]) < tri.stability_margin(com)


def test_stance_validation_messages(phantomx) -> None:
    with pytest.raises(ValueError, match="at least 3 support legs"):
        Stance.default(phantomx, ("RF", "LF"))
    with pytest.raises(ValueError, match=r"unknown legs \['XX'\]"):
        Stance.default(phantomx, ("RF", "LF", "XX"))
    with pytest.raises(ValueError, match=r"non-finite foot position for legs \['RM'\]"):
        Stance(("RF", "RM", "RR"), np.array([[0, 0, 0], [np.nan, 0, 0], [1, 1, 0]]))
