"""URDF import (planners.urdf) against a real robot file: the imported robot's forward
kinematics against the URDF's own, evaluated by yourdfpy (not by hexapose's code), its vendor
joint space, planning with it, and clear errors for chains it cannot represent."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from planners import LEG_NAMES, get_preset
from planners.errors import FieldError
from planners.kinematics import fk
from planners.planning import PlanningProblem, Status, backend_names, plan
from planners.robot import JOINT_FULL_NAMES
from planners.urdf import import_urdf
from planners.vendor import from_vendor, to_vendor

PATH = Path(__file__).parent / "data" / "phantomx_description" / "phantomx.urdf"
TEXT = PATH.read_text()
# the URDF has no foot link: 133 mm down the tibia (the PhantomX's tibia), along the tibia link's
# y axis, which points down at the servos' zero
FOOT = (0.0, 0.133, 0.0)
# its rotations are rounded to 4-6 digits (4.7123 for 3π/2, 1.5704 for π/2, 3.14159 for π): the
# same file with them exact is a chain hexapose's model represents exactly
EXACT = (
    TEXT.replace("4.7123", repr(1.5 * math.pi))
    .replace("1.5707", repr(math.pi / 2))
    .replace("1.5704", repr(math.pi / 2))
    .replace("3.14159", repr(math.pi))
)


def _worst_fk_gap(text: str, n: int, seed: int = 0) -> float:
    """Largest |foot(URDF, yourdfpy) − foot(hexapose)| (m) over the standing pose and ``n``
    random joint vectors within the imported limits, all legs."""
    res = import_urdf(text, foot=FOOT)
    robot = res.robot
    urdf = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False, load_collision_meshes=False)
    rng = np.random.default_rng(seed)
    standing = robot.default_feet_world - robot.default_body_position - robot.hip_body
    from planners.kinematics import ik

    q_stand = ik(standing, robot.link_lengths, robot.eta).q
    worst = 0.0
    for q in [q_stand, *rng.uniform(robot.q_min, robot.q_max, size=(n, 6, 3))]:
        q_vendor = to_vendor(q.ravel(), robot.joint_zero, JOINT_FULL_NAMES)
        names = [robot.joint_names[j] for j in JOINT_FULL_NAMES]
        urdf.update_cfg(dict(zip(names, q_vendor, strict=True)))
        ours = robot.hip_body + fk(q, robot.link_lengths, robot.eta)  # body frame
        for i, leg in enumerate(LEG_NAMES):
            found = res.legs[leg]
            T = urdf.get_transform(found["foot_link"], res.body_link)
            theirs = res.body_rotation @ (T[:3, :3] @ np.array(found["foot"]) + T[:3, 3])
            worst = max(worst, float(np.abs(theirs - ours[i]).max()))
    return worst


def test_fk_agrees_with_the_urdf_to_1e_9_m_where_the_model_represents_it() -> None:
    assert _worst_fk_gap(EXACT, 1000) < 1e-9


def test_the_real_file_agrees_to_what_its_rounded_rotations_allow() -> None:
    """4e-4 rad of rounding on a 0.25 m leg: 0.1 mm at most (measured 0.091 mm)."""
    gap = _worst_fk_gap(TEXT, 300)
    assert 1e-6 < gap < 1e-4


def test_what_was_found_and_what_was_assumed() -> None:
    res = import_urdf(PATH, foot=FOOT)
    robot = res.robot
    assert res.body_link == "MP_BODY" and res.legs["RF"]["joints"] == [
        "j_c1_rf",
        "j_thigh_rf",
        "j_tibia_rf",
    ]
    np.testing.assert_allclose(robot.link_lengths, [0.054, math.hypot(0.0645, 0.0145), 0.133])
    # x forward, y left in the URDF → hexapose's X right, Y forward
    np.testing.assert_allclose(robot.hip_body[0], [0.06164, 0.1248, 0.001116])
    assert robot.legs[0].coxa_mount_yaw == pytest.approx(math.pi / 4, abs=1e-4)
    assert robot.joint_names["LM.tibia"] == "j_tibia_lm"
    # the URDF's femur turns down for a positive angle: sign −1; its zero bends 12.7° down
    femur = robot.joint_zero["RF.femur"]
    assert femur.sign == -1 and femur.zero == pytest.approx(-math.atan2(0.0145, 0.0645), abs=1e-3)
    assert robot.actuators.coxa.velocity_max == pytest.approx(5.6548668)
    assert robot.actuators.femur.torque_max == pytest.approx(2.8)
    assert any("acceleration" in w for w in res.warnings)
    assert any("standing" in w for w in res.warnings)
    masses = [float(m) for m in __import__("re").findall(r'mass value="([0-9.eE+-]+)"', TEXT)]
    assert robot.mass == pytest.approx(sum(masses))


def test_vendor_angles_round_trip() -> None:
    robot = import_urdf(PATH, foot=FOOT).robot
    q = np.random.default_rng(1).uniform(robot.q_min, robot.q_max).ravel()
    back = from_vendor(
        to_vendor(q, robot.joint_zero, JOINT_FULL_NAMES), robot.joint_zero, JOINT_FULL_NAMES
    )
    np.testing.assert_allclose(back, q, atol=1e-15)


GOALS = np.radians([[3.0, 6.0, -7.0], [11.0, 7.0, -7.0], [0.0, 0.0, 10.0], [-8.0, 3.0, 4.0]])


@pytest.mark.parametrize("backend", [b for b in backend_names() if b not in ("step", "linear")])
def test_the_imported_robot_plans_the_bench_goals(backend: str) -> None:
    robot = import_urdf(PATH, foot=FOOT).robot
    for goal in GOALS:
        res = plan(PlanningProblem.create(robot, goal, budget_s=20), backend)
        assert res.status == Status.OK and res.report is not None and res.report.feasible, (
            backend,
            np.degrees(goal),
            res.message,
        )


def _edit(old: str, new: str, count: int = 1) -> str:
    assert old in EXACT
    return EXACT.replace(old, new, count)


@pytest.mark.parametrize(
    ("text", "hints", "names"),
    [
        (EXACT, {}, "foot"),  # no foot link and none given
        (
            _edit(
                '<joint name="j_tibia_rf" type="revolute">',
                '<joint name="j_tibia_rf" type="fixed">',
            ),
            {"foot": FOOT},
            "j_c1_rf",
        ),
        (_edit('xyz="0 -0.0645 -0.0145"', 'xyz="0 -0.0745 -0.0145"'), {"foot": FOOT}, "RF"),
        (_edit('<axis xyz="1 0 0"/>', '<axis xyz="0.9 0.1 0"/>'), {"foot": FOOT}, "j_c1_rf"),
        (TEXT.replace("_rf", "_xx"), {"foot": FOOT}, "leg_names"),
        ("<robot", {}, "urdf"),
        (EXACT, {"foot": FOOT, "body_link": "nope"}, "body_link"),
        (EXACT, {"foot": FOOT, "body_link": "base_link"}, "base_link"),
    ],
)
def test_a_chain_it_cannot_represent_is_refused_naming_it(text, hints, names) -> None:
    with pytest.raises(FieldError) as e:
        import_urdf(text, **hints)
    assert names in str(e.value) or names in e.value.loc, (str(e.value), e.value.loc)


def test_presets_keep_the_hexapose_convention() -> None:
    assert get_preset("phantomx").joint_zero is None


def test_leg_names_map_joints_the_names_do_not_say() -> None:
    text = EXACT.replace("_rf", "_xx")
    names = {f"j_c1_{t}": t.upper() for t in ("rm", "rr", "lr", "lm", "lf")} | {"j_c1_xx": "RF"}
    res = import_urdf(text, foot=FOOT, leg_names=names)
    assert res.legs["RF"]["joints"][0] == "j_c1_xx"
    assert res.robot == import_urdf(EXACT, foot=FOOT).robot.model_copy(
        update={"joint_names": res.robot.joint_names}
    )


def test_the_ros_output_is_in_the_vendor_joint_space() -> None:
    from app.outputs import ros_trajectory
    from planners.metrics import trajectory_torques

    robot = import_urdf(PATH, foot=FOOT).robot
    problem = PlanningProblem.create(robot, GOALS[0])
    res = plan(problem)
    traj = res.trajectory
    n = len(traj.t)
    tau = trajectory_torques(robot, problem.stance, traj)
    ros = ros_trajectory(traj, tau, robot)
    assert ros.joint_names == [robot.joint_names[j] for j in JOINT_FULL_NAMES]
    positions = np.array([p.positions for p in ros.points])
    np.testing.assert_allclose(
        positions, to_vendor(traj.q.reshape(n, -1), robot.joint_zero, JOINT_FULL_NAMES)
    )
    sign = np.array([robot.joint_zero[j].sign for j in JOINT_FULL_NAMES])
    np.testing.assert_allclose(
        np.array([p.velocities for p in ros.points]), sign * traj.qd.reshape(n, -1)
    )
    np.testing.assert_allclose(np.array([p.effort for p in ros.points]), sign * tau.reshape(n, -1))
    # and the URDF, driven by those positions, puts the feet where the plan has them
    urdf = yourdfpy.URDF.load(str(PATH), load_meshes=False, load_collision_meshes=False)
    res_import = import_urdf(PATH, foot=FOOT)
    urdf.update_cfg(dict(zip(ros.joint_names, positions[-1], strict=True)))
    T = urdf.get_transform("tibia_rf", res_import.body_link)
    foot_body = res_import.body_rotation @ (T[:3, :3] @ np.array(FOOT) + T[:3, 3])
    planned = robot.hip_body[0] + fk(traj.q[-1, 0], robot.link_lengths, robot.eta[0])
    assert np.abs(foot_body - planned).max() < 1e-4  # the file's rounded rotations


def test_the_service_reads_no_files_and_bad_names_are_field_errors() -> None:
    """URDF text only over HTTP: a file name (of a file that exists) is refused, not read."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    with pytest.raises(FieldError, match=r"urdf: neither URDF text nor a file name"):
        import_urdf("phantomx\x00.urdf")
    with TestClient(create_app(Settings(compute="thread"))) as c:
        for urdf in (str(PATH.resolve()), "/etc/hostname", "a\x00b"):
            r = c.post("/v1/robots/import", json={"urdf": urdf})
            assert r.status_code == 422, urdf
            detail = r.json()["detail"][0]
            assert detail["loc"] == ["body", "urdf"] and "reads no files" in detail["msg"]


def test_the_link_masses_are_the_urdf_links_each_joint_moves() -> None:
    """6 × the split is what the URDF's links below the six coxa joints weigh (walked down the
    tree here, independently of the importer's walk up), and less than the whole robot."""
    urdf = yourdfpy.URDF.load(io.StringIO(TEXT), load_meshes=False, load_collision_meshes=False)
    res = import_urdf(TEXT, foot=FOOT)
    split = res.robot.link_masses
    assert split is not None and min(split.coxa, split.femur, split.tibia) > 0
    below: dict[str, list[str]] = {}
    for j in urdf.robot.joints:
        below.setdefault(j.parent, []).append(j.child)

    def weight(link: str) -> float:
        inl = urdf.link_map[link].inertial
        own = float(inl.mass) if inl is not None and inl.mass else 0.0
        return own + sum(weight(c) for c in below.get(link, []))

    legs = sum(weight(urdf.joint_map[f["joints"][0]].child) for f in res.legs.values())
    assert 6 * (split.coxa + split.femur + split.tibia) == pytest.approx(legs, rel=1e-12)
    assert legs < res.robot.mass
