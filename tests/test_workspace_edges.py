"""The workspace's failure codes at their edges: the binding category of every bit of every leg,
the knee's fold limit through the PoseChecker, and a joint exactly at its limit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planners import Stance, get_preset
from planners.limits import Limits
from planners.workspace import (
    BITS_PER_LEG,
    CATEGORIES,
    LEG_BITS,
    STABILITY_BIT,
    UNEVALUATED,
    PoseChecker,
    binding_category,
    check_pose,
    failure_names,
)

PHX = get_preset("phantomx")
STANCE = Stance.default(PHX)


@pytest.mark.parametrize("leg", range(6))
@pytest.mark.parametrize("k", range(BITS_PER_LEG))
def test_each_bit_of_each_leg_has_its_category(leg: int, k: int) -> None:
    code = np.uint64(1) << np.uint64(BITS_PER_LEG * leg + k)
    assert CATEGORIES[binding_category(np.array([code]))[0]] == LEG_BITS[k]
    # with stability failing too, the leg's kind binds first
    both = code | (np.uint64(1) << np.uint64(STABILITY_BIT))
    assert CATEGORIES[binding_category(np.array([both]))[0]] == LEG_BITS[k]


def test_categories_in_order_and_the_special_ones() -> None:
    reach_rf = np.uint64(1)
    tibia_lm = np.uint64(1) << np.uint64(BITS_PER_LEG * 4 + 3)
    codes = np.array(
        [
            0,
            reach_rf | tibia_lm,
            tibia_lm,
            np.uint64(1) << np.uint64(STABILITY_BIT),
            UNEVALUATED,
            UNEVALUATED | reach_rf,
        ],
        dtype=np.uint64,
    )
    got = [CATEGORIES[c] for c in binding_category(codes)]
    assert got == ["feasible", "reach", "tibia", "stability", "unevaluated", "unevaluated"]
    assert failure_names(int(reach_rf | tibia_lm)) == ["RF.reach", "LM.tibia"]


def test_the_knee_fold_limit_through_the_pose_checker() -> None:
    """A tibia limit that allows the knee to fold fully: the inner reach bound is (l2 − l3)²,
    so a foot just outside it passes and just inside it fails as reach."""
    q_min = PHX.q_min.copy()
    q_min[:, 2] = -np.pi  # fully folded allowed
    lim = replace(Limits.from_robot(PHX), q_min=q_min, manipulability_floor=0.0)
    chk = PoseChecker(PHX, STANCE, lim)
    l2, l3 = PHX.link_lengths[1:]
    np.testing.assert_allclose(chk.d2_lo, (l2 - l3) ** 2)
    assert np.all(chk.d2_hi <= (l2 + l3) ** 2) and np.all(chk.d2_hi > chk.d2_lo)


def test_a_joint_exactly_at_its_limit_is_feasible_in_check_pose() -> None:
    p = PHX.default_body_position
    E = np.zeros(3)
    pf = check_pose(PHX, STANCE, p, E)
    assert pf.feasible
    q = pf.q
    lim = Limits.from_robot(PHX)
    i = 0  # RF
    q_max = lim.q_max.copy()
    q_max[i, 1] = q[0, 1]  # RF.femur's upper limit exactly at its angle
    assert check_pose(PHX, STANCE, p, E, replace(lim, q_max=q_max)).feasible
    q_max[i, 1] = np.nextafter(q[0, 1], -np.inf)
    pf = check_pose(PHX, STANCE, p, E, replace(lim, q_max=q_max))
    assert pf.failures == ("RF.femur",)
    q_min = lim.q_min.copy()
    q_min[i, 2] = q[0, 2]
    assert check_pose(PHX, STANCE, p, E, replace(lim, q_min=q_min)).feasible
