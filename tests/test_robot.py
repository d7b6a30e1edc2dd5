from __future__ import annotations

import json
import math

import pytest
from pydantic import ValidationError

from planners import LEG_NAMES, Robot, get_preset


def test_presets_valid_and_documented(robot) -> None:
    assert [leg.name for leg in robot.legs] == list(LEG_NAMES)
    for key in ("links", "hip_body", "coxa", "femur", "tibia", "actuators", "mass", "standing"):
        assert key in robot.sources, key
    assert robot.q_min.shape == robot.q_max.shape == (6, 3)
    assert not robot.q_min.flags.writeable


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_save_load_round_trip(robot, tmp_path, suffix) -> None:
    path = tmp_path / f"robot{suffix}"
    robot.save(path)
    assert Robot.load(path) == robot


def _bad(mutate) -> str:
    data = get_preset("phantomx").to_dict()
    mutate(data)
    with pytest.raises(ValidationError) as exc:
        Robot.model_validate(data)
    return str(exc.value)


def test_rejects_non_positive_length() -> None:
    msg = _bad(lambda d: d["links"].update(femur=-0.065))
    assert "links.femur" in msg and "-0.065" in msg


def test_rejects_min_above_max() -> None:
    msg = _bad(lambda d: d["legs"][2]["tibia"].update(min=0.5, max=-0.5))
    assert "legs.2.tibia" in msg and "min (0.5)" in msg and "max (-0.5)" in msg


def test_rejects_duplicate_and_missing_legs() -> None:
    def dup(d):
        d["legs"][1]["name"] = "RF"

    msg = _bad(dup)
    assert "duplicate legs ['RF']" in msg and "missing legs ['RM']" in msg


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_rejects_non_finite(value) -> None:
    msg = _bad(lambda d: d.update(mass=value))
    assert "mass" in msg


def test_rejects_non_finite_hip() -> None:
    msg = _bad(lambda d: d["legs"][0].update(hip_body=[math.nan, 0.1, 0.0]))
    assert "legs.0.hip_body" in msg and "finite" in msg


def test_rejects_hip_on_wrong_side() -> None:
    msg = _bad(lambda d: d["legs"][4].update(hip_body=[0.1, 0.0, 0.0]))
    assert "legs.LM.hip_body" in msg and "0.1" in msg


def test_rejects_standing_pose_outside_limits() -> None:
    msg = _bad(lambda d: d["legs"][1]["tibia"].update(min=-1.0, max=-0.5))
    assert "standing" in msg and "RM.tibia" in msg


def test_rejects_unknown_field_and_reports_json_file(tmp_path) -> None:
    data = get_preset("phantomx").to_dict()
    data["links"]["knee"] = 1.0
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValidationError, match=r"links\.knee"):
        Robot.load(path)


def test_leg_order_is_canonicalised() -> None:
    data = get_preset("phantomx").to_dict()
    data["legs"] = list(reversed(data["legs"]))
    assert [leg.name for leg in Robot.model_validate(data).legs] == list(LEG_NAMES)


def test_model_copy_revalidates_and_refreshes_arrays() -> None:
    robot = get_preset("phantomx")
    assert robot.com.tolist() == [0.0, 0.0, 0.0]
    moved = robot.model_copy(update={"com_body": (0.01, 0.02, 0.0)})
    assert moved.com.tolist() == [0.01, 0.02, 0.0]
    with pytest.raises(ValidationError, match="mass"):
        robot.model_copy(update={"mass": -1.0})


def test_link_masses_are_part_of_the_mass() -> None:
    base = get_preset("phantomx").to_dict()
    ok = Robot.model_validate({**base, "link_masses": {"coxa": 0.02, "femur": 0.05, "tibia": 0.03}})
    assert ok.link_masses is not None and ok.link_masses.femur == 0.05
    assert Robot.model_validate(ok.to_dict()) == ok
    heavy = {"coxa": 0.1, "femur": base["mass"], "tibia": 0.1}
    with pytest.raises(ValueError, match=r"link_masses: 6 legs weigh .* kg ≥ mass"):
        Robot.model_validate({**base, "link_masses": heavy})
    with pytest.raises(ValueError, match=r"link_masses\.femur"):
        Robot.model_validate({**base, "link_masses": {"coxa": 0.0, "femur": -1.0, "tibia": 0.0}})
