"""Body clearance replaces the old half-plane "foot behind the hip" rule (issue: correct plans
refused). Poses inside every joint limit are feasible unless a link really hits the body."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import quintic_trajectory
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import Stance, get_preset
from planners.clearance import clearance_fails
from planners.geometry import edge_lines
from planners.kinematics import IKReason, ik
from planners.planning import PlanningProblem, Status, plan
from planners.pose import feet_hip_from_pose
from planners.rotations import euler_to_matrix
from planners.verify import verify
from planners.workspace import PoseChecker, check_pose, failure_names, path_limit

PHX = get_preset("phantomx")
SQUARE = edge_lines(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))  # CCW


def wide_coxa_robot(radius: float = 0.016):
    """phantomx with coxae free over ±175°: only the body can stop a leg swinging inwards."""
    data = PHX.to_dict()
    for leg in data["legs"]:
        leg["coxa"] = {"min": -3.05, "max": 3.05}
    data["link_radius"] = radius
    return type(PHX).model_validate(data)


def test_the_reported_yaw_plan_is_feasible() -> None:
    res = plan(PlanningProblem.create(PHX, [0.45, 0, 0]))  # RR coxa −98°, limit −120°
    assert res.status == Status.OK, res.message
    rr = res.trajectory.q[-1, res.trajectory.support.index("RR"), 0]
    assert np.degrees(rr) < -90.0


@pytest.mark.parametrize(
    ("goal", "reach", "binding"),
    [
        (((0, 0, 0), (1.5, 0, 0)), 0.6765, {"RR.coxa", "LF.coxa"}),  # was 0.37 rad
        (((0.3, 0, 0), (0, 0, 0)), 0.1016, {"RM.singularity"}),  # was 0.085 m
    ],
)
def test_workspace_extends_to_the_joint_limits(goal, reach, binding) -> None:
    p0 = PHX.default_body_position
    dp, E = (np.array(v, float) for v in goal)
    res = path_limit(PHX, Stance.default(PHX), (p0, np.zeros(3)), (p0 + dp, E))
    size = np.linalg.norm(dp) + np.linalg.norm(E)
    assert res.fraction * size == pytest.approx(reach, abs=5e-4)
    assert set(res.failures) == binding


def test_clearance_function_on_a_square_body() -> None:
    hip_x, hip_y = np.array(1.0), np.array(0.5)  # middle of the right edge
    args = dict(hip_x=hip_x, hip_y=hip_y, edges=SQUARE, l1=0.1)
    out, inward = (1.0, 0.0), (-1.0, 0.0)
    along = (0.0, 1.0)  # grazing the edge line
    assert not clearance_fails(*out, 0.1, 0.3, radius=0.02, **args)
    assert clearance_fails(*inward, 0.1, 0.3, radius=0.0, **args)  # coxa inside the body
    assert clearance_fails(*along, 0.1, 0.3, radius=0.02, **args)  # links within the radius
    assert not clearance_fails(*along, 0.1, 0.3, radius=0.0, **args)  # touching is not hitting
    # 30° outwards from the edge: the femur start at d = 0.1 is 0.05 from the line
    u = (np.sin(np.radians(30)), np.cos(np.radians(30)))
    assert not clearance_fails(*u, 0.1, 0.3, radius=0.0499, **args)
    assert clearance_fails(*u, 0.1, 0.3, radius=0.0501, **args)
    # vectorised over leading shapes; NaN (r = 0) never fails here, IK flags it
    ux = np.array([1.0, -1.0, np.nan])
    got = clearance_fails(ux, np.zeros(3), 0.1, 0.3, radius=0.0, **args)
    assert got.tolist() == [False, True, False]


def _random_legs(seed: int, n: int, radius: float):
    """A random convex outline (a jittered regular polygon), hips on its vertices, on its edges
    and inside it, and ``n`` random legs per hip: directions, extents (some reaching behind the
    hip), NaN directions (r = 0)."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(3, 9))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k)) if k > 3 else np.array([0.0, 2.1, 4.2])
    poly = np.stack([np.cos(ang), np.sin(ang)], axis=1) * rng.uniform(0.05, 0.2)
    edges = edge_lines(poly)
    w = rng.uniform(0.0, 1.0, 4)
    hips = np.concatenate(
        [poly, 0.5 * (poly + np.roll(poly, -1, 0)), [w[:3] @ poly[:3] / w[:3].sum()]]
    )
    m = len(hips)
    phi = rng.uniform(0, 2 * np.pi, (n, m))
    ux, uy = np.cos(phi), np.sin(phi)
    ux[0, :] = uy[1, :] = np.nan
    d_near = rng.uniform(-0.05, 0.2, (n, m))
    d_far = d_near + rng.uniform(0.0, 0.2, (n, m))
    args = (ux, uy, d_near, d_far, hips[:, 0], hips[:, 1], edges, radius, 0.05)
    return args


@pytest.mark.parametrize("radius", [0.0, 1e-10, 0.016])
@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=40, deadline=None)
def test_the_point_test_gives_the_interval_overlaps_verdict(radius: float, seed: int) -> None:
    """The division-free point test (hips on or inside every edge line) decides exactly as the
    overlap of each link's extent with the ray's interval inside the outline, on random convex
    outlines with hips on vertices, on edges and inside, and links reaching behind the hip."""
    args = _random_legs(seed, 300, radius)
    got, want = clearance_fails(*args), clearance_fails(*args, by_intervals=True)
    assert got.dtype == bool and got.shape == want.shape
    np.testing.assert_array_equal(got, want)
    assert want.any() and not want.all()  # both verdicts occur


def test_a_hip_outside_the_outline_is_decided_by_the_intervals() -> None:
    ux, uy, d_near, d_far, hx, hy, edges, radius, l1 = _random_legs(7, 200, 0.016)
    hx, hy = hx * 1.5, hy * 1.5  # the vertex hips now lie outside their edge lines
    args = (ux, uy, d_near, d_far, hx, hy, edges, radius, l1)
    want = clearance_fails(*args, by_intervals=True)
    np.testing.assert_array_equal(clearance_fails(*args), want)


def test_body_clearance_is_named_by_ik_check_pose_kernel_and_verifier() -> None:
    robot = wide_coxa_robot()
    stance = Stance.default(robot, ["RM", "RR", "LM", "LF"])
    E = np.array([1.2, 0.0, 0.0])  # a yaw that swings the middle legs' links into the body
    p = robot.default_body_position
    idx = stance.leg_index
    feet_hip = feet_hip_from_pose(p, euler_to_matrix(E), stance.feet_world, robot.hip_body[idx])
    sol = ik(feet_hip, robot.link_lengths, robot.eta[idx], clearance=robot.clearance(idx))
    hit = sol.reason == IKReason.BODY_CLEARANCE
    assert hit.any() and not sol.reachable[hit].any() and np.isnan(sol.q[hit]).all()
    # without the clearance test the same legs are reachable, with their coxa past ±90°
    free = ik(feet_hip, robot.link_lengths, robot.eta[idx])
    assert free.reachable[hit].all() and (np.abs(free.q[hit, 0]) > np.pi / 2).all()
    names = {f"{stance.support[i]}.clearance" for i in np.nonzero(hit)[0]}
    pf = check_pose(robot, stance, p, E)
    assert names == set(pf.failures) == {"RM.clearance", "LM.clearance"}
    code = PoseChecker(robot, stance).codes(p[None], euler_to_matrix(E)[None])[0]
    assert set(failure_names(int(code))) == set(pf.failures)
    traj = quintic_trajectory(robot, stance, E, T=3.0, dt=0.02)
    rep = verify(robot, stance, traj)
    c = rep["reachability"]
    assert (
        c.status == "failed"
        and "body clearance" in c.detail
        and c.worst.leg in {n.split(".")[0] for n in names}
    )


def test_a_larger_link_radius_only_shrinks_the_workspace() -> None:
    thin, fat = wide_coxa_robot(0.0), wide_coxa_robot(0.03)
    stance = Stance.default(thin)
    p0 = thin.default_body_position
    a = path_limit(thin, stance, (p0, np.zeros(3)), (p0, np.array([2.5, 0, 0])))
    b = path_limit(fat, stance, (p0, np.zeros(3)), (p0, np.array([2.5, 0, 0])))
    assert 0 < b.fraction < a.fraction
    assert any(f.endswith(".clearance") for f in b.failures)


def test_outline_validation() -> None:
    data = PHX.to_dict()
    data["body_outline"] = [[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]]
    with pytest.raises(ValueError, match=r"hip of leg RF lies .* inside the outline"):
        type(PHX).model_validate(data)
    data["body_outline"] = [[-0.05, -0.1], [0.05, -0.1], [0.0, 0.0], [0.05, 0.1], [-0.05, 0.1]]
    with pytest.raises(ValueError, match="convex"):
        type(PHX).model_validate(data)
    data["body_outline"] = [[0.0, 0.0], [0.01, 0.0], [0.02, 0.0]]
    with pytest.raises(ValueError, match="collinear"):
        type(PHX).model_validate(data)


@pytest.mark.parametrize(
    ("name", "height"), [("phantomx", 0.0), ("phantomx", 0.02), ("pxmark4", 0.0)]
)
def test_map_keeps_all_the_volume_the_joint_limits_allow(name, height) -> None:
    """The review's measure: over a 21³ grid of ±25° postures the map kept only 57–66 % of the
    volume the joint limits allow. Now it keeps exactly the poses whose IK angles are inside every
    limit, away from singularity and stable (the presets' coxae never reach their body)."""
    from planners.kinematics import normalised_manipulability
    from planners.workspace import GridSpec, grid_poses, map_workspace

    robot = get_preset(name)
    stance = Stance.default(robot)
    a = np.radians(np.linspace(-25, 25, 21))
    grid = GridSpec(a, a, a, dz=np.array([height]))
    ws = map_workspace(robot, stance, grid)
    p, R = grid_poses(robot, grid)
    feet = feet_hip_from_pose(p, R, stance.feet_world, robot.hip_body)
    sol = ik(feet, robot.link_lengths, robot.eta)  # no clearance: the joint limits alone
    inside = np.all((sol.q >= robot.q_min) & (sol.q <= robot.q_max), axis=(1, 2))
    sing = np.all(normalised_manipulability(sol.q, robot.link_lengths) >= 0.05, axis=1)
    stable = stance.stability_margin(p) >= 0.015
    allowed = sol.reachable.all(axis=1) & inside & sing & stable
    assert allowed.sum() > 100
    np.testing.assert_array_equal(ws.mask.ravel(), allowed)


def test_the_point_test_applies_only_with_every_hip_inside_and_a_radius() -> None:
    """BodyClearance's edge rows and hip distances are the kernels' inputs; the point test
    (compiled workspace grid and verifier) applies with every hip on or inside every edge line
    and a radius and coxa of at least the touch tolerance, and not with a hip moved out."""
    from planners.clearance import BodyClearance

    robot = get_preset("phantomx")
    clear = robot.clearance(range(6))
    edges = edge_lines(robot.outline_hull)
    assert clear.edge_rows.shape == (len(edges), 3) and clear.hip_edge.shape == (6, len(edges))
    nx, ny, c = edges[1]
    np.testing.assert_allclose(
        clear.hip_edge[:, 1], nx * robot.hip_body[:, 0] + ny * robot.hip_body[:, 1] + c
    )
    l1 = float(robot.link_lengths[0])
    assert clear.point_test_applies(l1)
    out = BodyClearance(robot.hip_body[:, :2] * 1.5, edges, robot.link_radius)
    assert (out.hip_edge < 0).any() and not out.point_test_applies(l1)
    assert not BodyClearance(robot.hip_body[:, :2], edges, 0.0).point_test_applies(l1)
