"""Servo units (planners.servo): commands and back within half a unit, the servo range checked
after rounding (off by one tick fails), and the API's ``output: "servo"``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planners.planning import PlanningProblem, plan
from planners.robot import JOINT_FULL_NAMES
from planners.servo import PwmServo, TickServo, angles_of, commands_of, servo_for
from planners.urdf import import_urdf
from planners.vendor import to_vendor

URDF = Path(__file__).parent / "data" / "phantomx_description" / "phantomx.urdf"
AX12 = TickServo()
SERVOS = {"coxa": AX12, "femur": AX12, "tibia": AX12}
NAMES = ["RF.coxa", "RF.femur", "LM.tibia"]


def _robot(servos=None):
    robot = import_urdf(URDF, foot=(0.0, 0.133, 0.0)).robot
    return robot.model_copy(update={"servos": servos if servos is not None else SERVOS})


@given(
    q=st.lists(st.floats(-2.6, 2.6), min_size=3, max_size=3),
    calib=st.floats(-20, 20),
    reverse=st.booleans(),
)
def test_servo_units_round_trip_within_half_a_unit(q, calib, reverse) -> None:
    tick = TickServo(calibration=calib, unit=(-1 if reverse else 1) * AX12.unit)
    pwm = PwmServo(calibration=calib)
    for servo in (tick, pwm):
        servos = {"coxa": servo, "femur": servo, "tibia": servo}
        sent = np.rint(commands_of(np.array(q), servos, NAMES))
        back = angles_of(sent, servos, NAMES)
        assert np.all(np.abs(back - np.array(q)) <= abs(servo.unit) / 2 + 1e-12)


def test_an_ax12_is_512_at_its_zero_and_0_29_degrees_a_tick() -> None:
    c = commands_of(
        np.array([0.0, math.radians(150.0) - 1e-9, -math.radians(150.0)]), SERVOS, NAMES
    )
    np.testing.assert_allclose(c, [512.0, 1024.0, 0.0], atol=1e-6)
    assert math.degrees(AX12.unit) == pytest.approx(0.293, abs=1e-3)
    assert servo_for({"femur": AX12, "RF.femur": PwmServo()}, "RF.femur").kind == "pwm"
    assert servo_for({"femur": AX12, "RF.femur": PwmServo()}, "LM.femur").kind == "ticks"


GOAL = np.radians([3.0, 6.0, -7.0])


def _max_command(robot, res) -> tuple[float, str]:
    """The largest rounded command of the plan and its joint."""
    names = res.trajectory.joint_names
    n = len(res.trajectory.t)
    q = to_vendor(res.trajectory.q.reshape(n, -1), robot.joint_zero, names)
    cmd = np.rint(commands_of(q, robot.servos, names))
    k = int(np.argmax(cmd.max(axis=0)))
    return float(cmd[:, k].max()), names[k]


def test_the_range_check_fails_one_tick_past_the_servo_and_names_the_joint() -> None:
    robot = _robot()
    res = plan(PlanningProblem.create(robot, GOAL))
    assert res.ok and res.report["servo_range"].status == "passed"
    top, joint = _max_command(robot, res)
    # a servo whose largest command is exactly the plan's: passes; one tick less: fails there
    exact = {**SERVOS, joint: TickServo(maximum=top)}
    again = plan(PlanningProblem.create(robot.model_copy(update={"servos": exact}), GOAL))
    assert again.report["servo_range"].status == "passed"
    short = {**SERVOS, joint: TickServo(maximum=top - 1)}
    bad = plan(PlanningProblem.create(robot.model_copy(update={"servos": short}), GOAL))
    check = bad.report["servo_range"]
    assert not bad.ok and check.status == "failed"
    assert check.worst.joint == joint and check.worst.value == top and check.worst.limit == top - 1


def test_without_servo_models_the_check_is_skipped() -> None:
    res = plan(PlanningProblem.create(_robot({}), GOAL))
    assert res.ok and res.report["servo_range"].status == "skipped"


def test_the_api_outputs_integer_commands_with_the_vendor_names() -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    robot = _robot()
    body = {"robot": robot.to_dict(), "goal": {"euler": GOAL.tolist()}, "output": "servo"}
    with TestClient(create_app(Settings(compute="thread"))) as c:
        r = c.post("/v1/plan", json=body)
        assert r.status_code == 200, r.text
        servo = r.json()["servo"]
        assert servo["joint_names"][:3] == ["j_c1_rf", "j_thigh_rf", "j_tibia_rf"]
        assert servo["units"][0] == "tick" and all(
            isinstance(v, int) for v in servo["positions"][0]
        )
        res = plan(PlanningProblem.create(robot, GOAL, dt=0.01))
        q = to_vendor(
            res.trajectory.q.reshape(len(res.trajectory.t), -1), robot.joint_zero, JOINT_FULL_NAMES
        )
        np.testing.assert_array_equal(
            np.array(servo["positions"]), np.rint(commands_of(q, robot.servos, JOINT_FULL_NAMES))
        )
        assert servo["speeds"] is not None and min(min(row) for row in servo["speeds"]) >= 0
        no_servos = {**body, "robot": _robot({}).to_dict()}
        r = c.post("/v1/plan", json=no_servos)
        assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "output"]
        assert "RF.coxa" in r.json()["detail"][0]["msg"]
