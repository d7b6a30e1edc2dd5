"""The robot's shape for drawing (planners.skeleton): links of the right lengths, planted feet
where the stance has them at every sample, the knee on the coxa's line, the outline moving
with the body; and the API's ``geometry``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.planning import PlanningProblem, plan
from planners.skeleton import skeleton

ROBOT = get_preset("phantomx")


@settings(max_examples=15, deadline=None)
@given(
    goal=st.lists(st.floats(-0.12, 0.12), min_size=3, max_size=3),
    support=st.sampled_from([None, ("RF", "RR", "LM"), ("RF", "RM", "RR", "LR", "LF")]),
)
def test_links_have_their_lengths_and_the_planted_feet_stay(goal, support) -> None:
    stance = Stance.default(ROBOT, support)
    res = plan(PlanningProblem.create(ROBOT, np.array(goal), stance=stance, dt=0.02))
    if not res.ok:
        return
    sk = skeleton(ROBOT, stance, res.trajectory)
    hip, knee, ankle, foot = (sk.points[:, :, k] for k in range(4))
    for a, b, length in ((hip, knee, 0), (knee, ankle, 1), (ankle, foot, 2)):
        np.testing.assert_allclose(np.linalg.norm(b - a, axis=-1), ROBOT.link_lengths[length])
    np.testing.assert_allclose(foot, np.broadcast_to(stance.feet_world, foot.shape), atol=1e-9)
    # the knee is level with the hip in the body frame (the coxa turns about the body's Z)
    R = res.trajectory.R
    rel = np.einsum("nji,nmj->nmi", R, knee - hip)
    np.testing.assert_allclose(rel[..., 2], 0.0, atol=1e-12)
    # the outline is the body's, carried by the pose
    p0 = res.trajectory.position[0]
    np.testing.assert_allclose(sk.outline[0, :, :2], ROBOT.outline_hull + p0[:2], atol=1e-12)
    np.testing.assert_allclose(sk.margin, stance.stability_margin(sk.com))


def test_the_api_returns_the_geometry_at_the_output_samples() -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    body = {"goal": {"euler": [0.05, 0.07, -0.1]}, "geometry": True, "options": {"dt": 0.05}}
    with TestClient(create_app(Settings(compute="thread"))) as c:
        r = c.post("/v1/plan", json=body)
        assert r.status_code == 200, r.text
        g = r.json()["geometry"]
        assert g["times"] == r.json()["trajectory"]["times"]
        assert np.array(g["points"]).shape == (len(g["times"]), 6, 4, 3)
        feet = np.array(g["points"])[:, :, 3]
        np.testing.assert_allclose(feet[-1], feet[0], atol=1e-9)
        r = c.post("/v1/plan", json={**body, "output": "none"})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "geometry"]


@pytest.mark.parametrize("leg", range(6))
def test_the_foot_is_the_legs_forward_kinematics(leg: int) -> None:
    from planners.kinematics import fk

    stance = Stance.default(ROBOT)
    res = plan(PlanningProblem.create(ROBOT, np.radians([3.0, 4.0, -5.0]), dt=0.05))
    sk = skeleton(ROBOT, stance, res.trajectory)
    tr = res.trajectory
    foot_body = ROBOT.hip_body[leg] + fk(tr.q[:, leg], ROBOT.link_lengths, ROBOT.eta[leg])
    world = tr.position + np.einsum("nij,nj->ni", tr.R, foot_body)
    np.testing.assert_allclose(sk.points[:, leg, 3], world, atol=1e-12)
