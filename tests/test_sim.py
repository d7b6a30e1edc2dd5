"""Physics replay (planners.sim) on real MuJoCo: the model's feet where hexapose's FK puts them,
a robot standing still stays still, and the strategies' effect on the body in the order the
paper argues: the quintic smooth, linear and step jerky, step saturating and lifting feet."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from planners import LEG_NAMES, Stance, get_preset
from planners.kinematics import fk
from planners.planning import PlanningProblem, plan
from planners.rotations import euler_to_matrix
from planners.sim import available
from planners.sim.mjcf import robot_mjcf
from planners.sim.replay import Servos, replay

ROBOT = get_preset("phantomx")
STANCE = Stance.default(ROBOT)
GOAL = np.radians([3.0, 6.0, -7.0])


def test_the_model_puts_the_feet_where_the_fk_does() -> None:
    from scipy.spatial.transform import Rotation

    assert available()
    m = mujoco.MjModel.from_xml_string(robot_mjcf(ROBOT))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    sites = [m.site(f"{leg}_foot").id for leg in LEG_NAMES]
    worst = 0.0
    for k in range(1001):
        q = rng.uniform(ROBOT.q_min, ROBOT.q_max) if k else np.zeros((6, 3))
        p = rng.uniform(-0.1, 0.1, 3) + ROBOT.default_body_position
        E = rng.uniform(-0.3, 0.3, 3)
        R = euler_to_matrix(E)
        x, y, z, w = Rotation.from_matrix(R).as_quat()
        d.qpos[:3], d.qpos[3:7], d.qpos[7:] = p, [w, x, y, z], q.ravel()
        mujoco.mj_kinematics(m, d)
        ours = p + (ROBOT.hip_body + fk(q, ROBOT.link_lengths, ROBOT.eta)) @ R.T
        worst = max(worst, float(np.abs(d.site_xpos[sites] - ours).max()))
    assert worst < 1e-9
    assert m.body_mass.sum() == pytest.approx(ROBOT.mass)


def test_a_per_link_mass_split_puts_each_link_at_its_middle() -> None:
    """With ``link_masses`` each link weighs its share at its middle, the body the rest; the
    robot still weighs its mass, its feet are still where the FK puts them, and it stands still."""
    split = ROBOT.model_copy(update={"link_masses": {"coxa": 0.02, "femur": 0.05, "tibia": 0.03}})
    split = type(ROBOT).model_validate(split.to_dict())
    m = mujoco.MjModel.from_xml_string(robot_mjcf(split))
    assert m.body_mass.sum() == pytest.approx(split.mass)
    assert m.body_mass[m.body("RF_femur").id] == pytest.approx(0.05)
    assert m.body_mass[m.body("body").id] == pytest.approx(split.mass - 6 * 0.10)
    l2 = float(split.link_lengths[1])
    assert np.allclose(m.body_ipos[m.body("RF_femur").id], [l2 / 2, 0.0, 0.0])
    assert np.allclose(m.body_ipos[m.body("LF_femur").id], [-l2 / 2, 0.0, 0.0])
    d = mujoco.MjData(m)
    q = np.random.default_rng(1).uniform(split.q_min, split.q_max)
    d.qpos[:3], d.qpos[3:7], d.qpos[7:] = split.default_body_position, [1, 0, 0, 0], q.ravel()
    mujoco.mj_kinematics(m, d)
    sites = [m.site(f"{leg}_foot").id for leg in LEG_NAMES]
    ours = split.default_body_position + split.hip_body + fk(q, split.link_lengths, split.eta)
    assert np.abs(d.site_xpos[sites] - ours).max() < 1e-9
    res = plan(PlanningProblem.create(split, np.zeros(3), dt=0.005))
    rep = replay(split, Stance.default(split), res.trajectory)
    assert max(rep.slip.values()) < 1e-4 and rep.residual_oscillation < 1e-4


def _replay(backend: str, goal=GOAL, **kw):
    res = plan(PlanningProblem.create(ROBOT, goal, dt=0.005), backend)
    assert res.trajectory is not None, res.message
    return res, replay(ROBOT, STANCE, res.trajectory, **kw)


def test_standing_still_stays_still(monkeypatch) -> None:
    from planners.sim import mjcf

    res, rep = _replay("quintic", np.zeros(3))
    assert max(rep.slip.values()) < 1e-4 and rep.residual_oscillation < 1e-4
    assert max(rep.lift_off.values()) == 0.0 and rep.saturated == 0.0
    # the feet rest a little into the floor (soft contact), the body that much lower: never
    # above the plan, never more than a few mm
    assert 2e-4 < rep.foot_sink < 3e-3
    assert rep.position_max == pytest.approx(rep.foot_sink, abs=5e-4)
    monkeypatch.setattr(mjcf, "CONTACT", "")  # MuJoCo's default soft contact sinks deeper
    soft = replay(ROBOT, STANCE, res.trajectory)
    assert soft.foot_sink > 3 * rep.foot_sink


def test_the_quintic_is_smooth_and_the_jumps_are_not() -> None:
    """The paper's comparison on one goal: peak body angular acceleration, residual
    oscillation, slip, lift-off and saturation of step, linear and the quintic."""
    q_res, quintic = _replay("quintic")
    _, linear = _replay("linear")
    _, step = _replay("step")
    assert q_res.ok and quintic.saturated == 0.0 and max(quintic.lift_off.values()) == 0.0
    assert max(quintic.slip.values()) < 1e-3
    assert quintic.peak_angular_acceleration < linear.peak_angular_acceleration / 5
    assert linear.peak_angular_acceleration < step.peak_angular_acceleration
    assert quintic.residual_oscillation < linear.residual_oscillation / 5
    assert step.saturated > 0.0 and max(step.lift_off.values()) > 0.0
    # the body follows the quintic to within a degree: the servos sag, they do not lag behind
    assert quintic.euler_max < np.radians(1.0)


def test_every_verified_back_end_keeps_its_feet() -> None:
    for backend in ("toppra", "ruckig"):
        res, rep = _replay(backend)
        assert res.ok and max(rep.slip.values()) < 1e-3 and rep.saturated == 0.0, backend
        assert rep.peak_angular_acceleration < 20.0, (backend, rep.peak_angular_acceleration)


def test_standing_load_is_shared_by_stiffness_not_by_minimum_norm() -> None:
    """Settled in the start pose, the simulated corner legs carry the torques the
    stiffness-weighted rule predicts (the femur and tibia within 5 %), where the minimum-norm
    rule has the tibia's sign wrong: pinned feet on compliant legs push outward too."""
    _, rep = _replay("quintic", np.zeros(3))
    s = rep.series
    k = int(np.argmax(s["t"] >= 0)) - 1  # the last settling step
    sim, stiff, norm = (
        s[key][k].reshape(6, 3) for key in ("torque", "predicted_stiffness", "predicted")
    )
    corners = [LEG_NAMES.index(leg) for leg in ("RF", "RR", "LF", "LR")]
    assert np.allclose(stiff[corners, 1:], sim[corners, 1:], rtol=0.05, atol=2e-3)
    assert np.all(np.sign(norm[corners, 2]) != np.sign(sim[corners, 2]))
    assert np.abs(stiff - sim).max() < 0.5 * np.abs(norm - sim).max()


def test_servo_options_run_and_the_steps_are_known_beforehand() -> None:
    res, plain = _replay("quintic")
    for servos in (Servos(feedforward=True), Servos(torque_speed=True)):
        rep = replay(ROBOT, STANCE, res.trajectory, servos=servos)
        assert rep.steps == plain.steps == round((0.5 + res.trajectory.duration + 0.5) / 0.002)
        assert max(rep.slip.values()) < 1e-3
    for by_joint in (plain.predicted_over_simulated, plain.stiffness_over_simulated):
        ratios = np.array(list(by_joint.values()))
        assert len(ratios) == 18 and np.all(np.isfinite(ratios))
        assert 0.5 < np.median(ratios) < 2.0


def test_a_replay_past_its_deadline_stops_on_time() -> None:
    import time

    from planners.sim.replay import DEADLINE_EVERY, ReplayBudgetError

    res = plan(PlanningProblem.create(ROBOT, GOAL, dt=0.005))
    with pytest.raises(ReplayBudgetError, match=r"after 0 of \d+ physics steps"):
        replay(ROBOT, STANCE, res.trajectory, deadline=time.perf_counter() - 1.0)
    long = {"settle_s": 2.0, "hold_s": 2.0, "dt": 0.0005}  # ~9,000 steps: well past 0.15 s
    with pytest.raises(ReplayBudgetError) as cut:
        replay(ROBOT, STANCE, res.trajectory, deadline=time.perf_counter() + 0.15, **long)
    assert 0 < cut.value.done < cut.value.steps and cut.value.done % DEADLINE_EVERY == 0


def test_an_unstable_or_undefined_replay_says_so(tmp_path, monkeypatch, caplog) -> None:
    from dataclasses import replace as with_

    from planners.sim.replay import ReplayError

    monkeypatch.chdir(tmp_path)
    res = plan(PlanningProblem.create(ROBOT, GOAL, dt=0.005))
    brittle = Servos(kp=(500.0,) * 3, kd=(0.0,) * 3, armature=(1e-6,) * 3)
    with pytest.raises(ReplayError, match=r"went unstable.*lower the servo gains"):
        replay(ROBOT, STANCE, res.trajectory, servos=brittle, dt=0.005)
    # MuJoCo's warnings go to the log, not to a MUJOCO_LOG.TXT in the working directory
    assert "simulation is unstable" in caplog.text and not list(tmp_path.iterdir())
    q = res.trajectory.q.copy()
    q[7, 2] = np.nan  # a foot out of reach at the eighth sample
    at = res.trajectory.t[7]
    with pytest.raises(ReplayError, match=rf"undefined at t = {at:.4f} s"):
        replay(ROBOT, STANCE, with_(res.trajectory, q=q))


@pytest.mark.alone
def test_the_api_replays_within_the_budget_and_compare_adds_the_columns() -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    goal = {"euler": GOAL.tolist()}
    with TestClient(create_app(Settings(compute="thread"))) as c:
        info = c.get("/v1/simulator").json()
        assert info["available"] and info["engine"] == "mujoco"
        r = c.post("/v1/simulate", json={"goal": goal, "simulation": {"series": True}})
        assert r.status_code == 200, r.text
        sim = r.json()["simulation"]
        assert r.json()["plan"]["status"] == "ok" and sim["saturated"] == 0.0
        assert len(sim["series"]["times"]) == sim["steps"]
        assert len(sim["series"]["predicted_torque"][0]) == 18
        # a long replay's series is thinned to at most 5,000 records, in time order
        long = {"series": True, "settle_s": 2.0, "hold_s": 2.0, "dt": 0.0005}
        r = c.post("/v1/simulate", json={"goal": goal, "simulation": long})
        sim = r.json()["simulation"]
        times = np.array(sim["series"]["times"])
        assert sim["steps"] > 5_000 >= len(times) >= sim["steps"] / 2 - 1
        assert np.all(np.diff(times) > 0) and times[0] == pytest.approx(-2.0)
        # a budget the replay cannot fit: refused before it starts, saying why
        r = c.post("/v1/simulate", json={"goal": goal, "options": {"budget_s": 0.05}})
        assert r.status_code == 200 and "simulation" not in r.json()
        assert "budget" in r.json()["message"]
        brittle = {"kp": [500.0] * 3, "kd": [0.0] * 3, "armature": [1e-6] * 3}
        spec = {"servos": brittle, "dt": 0.005}
        r = c.post("/v1/simulate", json={"goal": goal, "simulation": spec})
        assert r.status_code == 200 and "went unstable" in r.json()["message"]
        r = c.post("/v1/simulate", json={"goal": goal, "simulation": {"servos": {"kp": [0, 1, 1]}}})
        assert r.status_code == 422
        assert r.json()["detail"][0]["loc"] == ["body", "simulation", "servos", "kp", 0]
        body = {"goal": goal, "backends": ["quintic", "step"], "simulate": True}
        rows = c.post("/v1/plan/compare", json=body).json()["rows"]
        peaks = {row["backend"]: row["simulation"]["peak_angular_acceleration"] for row in rows}
        assert peaks["quintic"] < peaks["step"] / 5


def test_the_cli_prints_the_replay_and_draws_it(tmp_path) -> None:
    from typer.testing import CliRunner

    from app.cli import cli

    out = tmp_path / "sim.png"
    r = CliRunner().invoke(cli, ["simulate", "--yaw", "3", "--pitch", "6", "--plot", str(out)])
    assert r.exit_code == 0, r.output
    assert "peak body angular acceleration" in r.output and out.read_bytes()[:4] == b"\x89PNG"
    r = CliRunner().invoke(cli, ["simulate", "--pitch", "40"])
    assert r.exit_code == 1 and "not simulated" in r.output


def test_without_the_sim_extra_the_service_says_so_and_still_plans() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'mujoco':\n"
        "            raise ImportError('blocked')\n"
        "sys.meta_path.insert(0, Block())\n"
        "import importlib.util\n"
        "importlib.util.find_spec = lambda n, *a: None if n == 'mujoco' else _find(n, *a)\n"
        "from fastapi.testclient import TestClient\n"
        "from app.main import create_app\n"
        "from app.settings import Settings\n"
        "with TestClient(create_app(Settings(compute='thread'))) as c:\n"
        "    assert c.get('/v1/simulator').json() == {'available': False}\n"
        "    r = c.post('/v1/simulate', json={'goal': {'euler': [0, 0.05, 0]}})\n"
        "    assert r.status_code == 422, r.text\n"
        "    assert r.json()['detail'][0]['loc'] == ['body', 'simulation'], r.text\n"
        "    assert c.post('/v1/plan', json={'goal': {'euler': [0, 0.05, 0]}}).status_code == 200\n"
        "print('ok')\n"
    )
    code = code.replace(
        "import importlib.util\n", "import importlib.util\n_find = importlib.util.find_spec\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]
