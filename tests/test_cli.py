"""The command line as a new user meets it: bad options are one line and exit 2, never a
traceback; infeasible exits 1; files and figures are written; --url uses a live service."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from app.cli import cli
from planners import Robot, get_preset

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def run(*args: str):
    return runner.invoke(cli, list(args), catch_exceptions=False)


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["plan", "--dt", "0"], "--dt"),
        (["plan", "--pitch", "nan"], "--pitch"),
        (["plan", "--support", "XX,RF,RM"], "--support"),
        (["plan", "--support", "RF,RM"], "--support"),
        (["plan", "--path", "spline"], "--path"),
        (["plan", "--duration", "-1"], "--duration"),
        (["plan", "--robot", "missing.yaml"], "no such file"),
        (["plan", "--robot", "hexbot"], "hexbot"),
        (["plan", "--backend", "nope"], "nope"),
        (["fk", "--leg", "XX", "--q", "0,0,0"], "--leg"),
        (["fk", "--leg", "RF", "--q", "0,0"], "--q"),
        (["ik", "--leg", "RF", "--foot", "a,b,c"], "--foot"),
        (["workspace", "--n", "1"], "--n"),
        (["ranges", "--euler", "0,1"], "--euler"),
        (["ranges", "--support", "RF,RM"], "--support"),
        (["robots", "export", "hexbot"], "hexbot"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(args, names) -> None:
    r = run(*args)
    assert r.exit_code == 2, (r.exit_code, r.output)
    err = r.stderr.strip()
    assert names in err and "Traceback" not in r.output
    assert len(err.splitlines()) <= 2, err  # one message (wrapped at most once)


def test_a_robot_file_that_fails_validation(tmp_path) -> None:
    data = get_preset("phantomx").to_dict()
    data["links"]["femur"] = -0.065
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    r = run("plan", "--robot", str(f))
    assert r.exit_code == 2 and "links.femur" in r.stderr and "greater than 0" in r.stderr


def test_exit_codes_ok_and_infeasible_and_report_units() -> None:
    r = run("plan", "--yaw", "3", "--pitch", "4", "--roll", "-5")
    assert r.exit_code == 0, r.output
    assert "unit" in r.output and "rad/s²" in r.output and "joint_acceleration" in r.output
    assert "consistency" in r.output and "foot_drift" in r.output  # names not truncated
    r = run("plan", "--pitch", "40")
    assert r.exit_code == 1 and "infeasible" in r.output


def test_plot_says_why_nothing_is_drawn(tmp_path) -> None:
    r = run("plan", "--pitch", "40", "--plot", str(tmp_path / "p.png"))
    assert r.exit_code == 1 and "nothing written" in r.output
    assert not (tmp_path / "p.png").exists()


def test_csv_npz_and_plot(tmp_path) -> None:
    r = run(
        "plan",
        "--yaw",
        "3",
        "--roll",
        "-4",
        "--dt",
        "0.02",
        "--csv",
        str(tmp_path / "q.csv"),
        "--npz",
        str(tmp_path / "q.npz"),
        "--plot",
        str(tmp_path / "p.png"),
    )
    assert r.exit_code == 0, r.output
    rows = list(csv.reader((tmp_path / "q.csv").open()))
    assert rows[0][0] == "t_s" and rows[0][1] == "RF.coxa.position_rad" and len(rows[0]) == 55
    data = np.load(tmp_path / "q.npz")
    assert data["q"].shape == (len(rows) - 1, 6, 3) and data["tau"].shape == data["q"].shape
    np.testing.assert_allclose(
        np.array(rows[1:], float)[:, 1:19], data["q"].reshape(-1, 18), rtol=1e-9, atol=1e-12
    )
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_compare_fk_ik_and_robots_export(tmp_path) -> None:
    r = run("compare", "--yaw", "3", "--backends", "quintic,linear")
    assert r.exit_code == 0 and "quintic" in r.output and "linear" in r.output
    r = run("fk", "--leg", "RF", "--q", "45,0,-90")
    assert r.exit_code == 0 and "hip" in r.output and "0.08273" in r.output  # x = (l1+l2) cos45°
    r = run("ik", "--leg", "RF", "--foot", "0.12,0,-0.09")
    assert r.exit_code == 0 and "coxa" in r.output
    r = run("ik", "--leg", "RF", "--foot", "0.5,0,0")
    assert r.exit_code == 1 and "unreachable" in r.output
    out = tmp_path / "px.yaml"
    r = run("robots", "export", "phantomx", "--out", str(out))
    assert r.exit_code == 0
    text = out.read_text()
    assert text.startswith("# hexapose robot description") and "Units: metres" in text
    assert Robot.load(out) == get_preset("phantomx")  # editable and loads back
    assert "phantomx" in run("robots").output


def test_python_m_planners_help() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "planners", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert out.returncode == 0 and "usage" in out.stdout.lower()
    out = subprocess.run(
        [sys.executable, "-m", "planners", "1", "2"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert out.returncode == 2 and "three angles" in out.stderr


def test_retarget_draws_both_pieces_joined(tmp_path) -> None:
    r = run(
        "plan",
        "--yaw",
        "11",
        "--pitch",
        "7",
        "--roll",
        "-7",
        "--dt",
        "0.005",
        "--retarget-at",
        "0.2",
        "--then-yaw",
        "-4",
        "--then-roll",
        "5",
        "--npz",
        str(tmp_path / "j.npz"),
        "--plot",
        str(tmp_path / "j.png"),
    )
    assert r.exit_code == 0, r.output
    assert "retarget at t = 0.2 s" in r.output and "ruckig: ok" in r.output
    data = np.load(tmp_path / "j.npz")
    t, q = data["t"], data["q"]
    assert np.all(np.diff(t) > 0) and t[-1] > 0.3
    k = int(np.searchsorted(t, 0.2))
    assert np.abs(q[k] - q[k - 1]).max() < 0.01  # no jump at the junction (one 5 ms step)
    assert (tmp_path / "j.png").read_bytes()[:4] == b"\x89PNG"
    r = run("plan", "--pitch", "40", "--retarget-at", "0.1")
    assert r.exit_code == 2 and "not ok" in r.stderr


def test_ranges_prints_each_axis_in_degrees_and_mm_and_exits_1_when_infeasible() -> None:
    from planners import Stance
    from planners.workspace.ranges import posture_ranges

    robot = get_preset("phantomx")
    r = run("ranges", "--support", "RF,RR,LM", "--euler", "5,0,0")
    assert r.exit_code == 0, r.output
    res = posture_ranges(
        robot,
        Stance.default(robot, ["RF", "RR", "LM"]),
        robot.default_body_position,
        np.radians([5.0, 0.0, 0.0]),
    )
    yaw, z = res.ranges[0], res.ranges[5]
    assert f"{np.degrees(yaw.high):.3f}°" in r.output  # degrees at the CLI's edge
    assert f"{z.low * 1e3:.3f} mm" in r.output  # mm for the shifts
    assert "RF.coxa" in r.output and "search span" not in r.output
    r = run("ranges", "--euler", "0,35,0")
    assert r.exit_code == 1 and "infeasible" in r.output and "LM.reach" in r.output


URDF = ROOT / "tests" / "data" / "phantomx_description" / "phantomx.urdf"


def test_robots_import_prints_what_it_found_and_writes_a_loadable_yaml(tmp_path) -> None:
    out = tmp_path / "px.yaml"
    r = run("robots", "import", str(URDF), "--foot", "0,0.133,0", "--yaml", str(out))
    assert r.exit_code == 0, r.output
    assert "j_thigh_rf" in r.output and "MP_BODY" in r.output and "assumed:" in r.output
    robot = Robot.load(out)
    assert robot.joint_names["LF.tibia"] == "j_tibia_lf" and robot.joint_zero["RF.femur"].sign == -1
    r = run("plan", "--robot", str(out), "--yaw", "3", "--pitch", "4")
    assert r.exit_code == 0, r.output
    r = run("robots", "import", str(URDF))  # no foot link, none given
    assert r.exit_code == 2 and "foot" in r.stderr
