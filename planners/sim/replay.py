"""Replay a plan on the MuJoCo model of its robot (:mod:`planners.sim.mjcf`) and report what the
body really does: settle on the feet in the start pose, run the plan, hold the end.

Servos: each joint a position servo, torque ``kp (q_ref − q) + kd (q̇_ref − q̇)`` (+ the plan's
predicted torque with ``feedforward``), clamped to the joint's torque limit (and, with
``torque_speed``, to the torque-speed line at the joint's speed); each joint has a reflected
rotor inertia ``armature``, as a geared servo does. References are the plan's q and q̇,
interpolated at the physics step. The default gains make a stiff hobby servo: 1° of sag under
0.35 N·m. Legs not in the stance hold their standing angles with the femur raised 0.6 rad.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..metrics import trajectory_torques
from ..robot import JOINT_NAMES, LEG_NAMES, Robot
from ..rotations import euler_to_matrix, matrix_to_euler
from ..stance import Stance
from ..trajectory import Trajectory
from .mjcf import robot_mjcf


@dataclass(frozen=True)
class Servos:
    """Servo gains per joint type (coxa, femur, tibia): N·m/rad, N·m·s/rad, kg·m²."""

    kp: tuple[float, float, float] = (20.0, 20.0, 20.0)
    kd: tuple[float, float, float] = (0.3, 0.3, 0.3)
    armature: tuple[float, float, float] = (2e-3, 2e-3, 2e-3)
    torque_speed: bool = False
    feedforward: bool = False


@dataclass(frozen=True)
class SimReport:
    """What the simulated body did. Angles rad, lengths m, torques N·m, times s.

    ``euler_rms``/``euler_max`` and ``position_rms``/``position_max``: body tracking against the
    plan during the motion; ``peak_angular_acceleration``: of the body during the motion (the
    finite-differenced angular velocity averaged over five physics steps);
    ``residual_oscillation``: peak to peak of the body's angles over the hold; ``slip`` and
    ``lift_off`` per foot: the largest horizontal travel from where it settled, and the share
    of samples it did not touch the floor; ``foot_sink``: the deepest any support foot's point
    went below the ground plane (how far the soft contact let it into the floor);
    ``peak_torque`` per joint (leg order, coxa-femur-tibia) against ``torque_limit``;
    ``saturated``: share of samples with a joint at its limit; ``friction_use``: the largest
    |tangential| / (μ · normal) foot force; ``predicted_over_simulated``: per support joint, the
    plan's predicted peak torque (the verifier's minimum-norm foot forces) over the simulated
    one during the motion; ``stiffness_over_simulated``: the same with the stiffness-weighted
    foot forces of the servo gains (:func:`planners.statics.foot_forces_stiffness`);
    ``realtime_factor``: simulated seconds per wall second. ``series``: per step ``t``,
    ``euler``, ``alpha``, ``torque`` and ``q`` ``(steps, 18)``, and ``predicted`` /
    ``predicted_stiffness`` ``(steps, 18)``: the plan's torques under each rule at the step's
    plan time (held outside [0, T]; zero for legs in the air)."""

    euler_rms: float
    euler_max: float
    position_rms: float
    position_max: float
    peak_angular_acceleration: float
    residual_oscillation: float
    slip: dict[str, float]
    lift_off: dict[str, float]
    foot_sink: float
    peak_torque: dict[str, float]
    torque_limit: dict[str, float]
    saturated: float
    friction_use: float
    predicted_over_simulated: dict[str, float]
    stiffness_over_simulated: dict[str, float]
    realtime_factor: float
    steps: int
    series: dict[str, np.ndarray] = field(repr=False, default_factory=dict)


def _quat(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


_log = logging.getLogger(__name__)


def _warned(text: str) -> None:
    _log.warning("mujoco: %s", text.strip())


def _setup(robot: Robot, servos: Servos, friction: float | None, dt: float) -> tuple[Any, Any, Any]:
    import mujoco  # only here: the [sim] extra

    # MuJoCo's own handler appends to MUJOCO_LOG.TXT in the working directory: log instead
    # (an unstable state is also detected and reported, see _unstable)
    mujoco.set_mju_user_warning(_warned)

    m = mujoco.MjModel.from_xml_string(robot_mjcf(robot, friction=friction, timestep=dt))
    m.dof_armature[6:] = np.tile(servos.armature, 6)
    m.jnt_actfrclimited[1:] = 1
    return mujoco, m, mujoco.MjData(m)


def replay(
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    *,
    servos: Servos | None = None,
    friction: float | None = None,
    settle_s: float = 0.5,
    hold_s: float = 0.5,
    dt: float = 0.002,
    deadline: float | None = None,
) -> SimReport:
    """Simulate ``traj`` (a verified plan for ``stance``; every leg not in the stance is held
    at its start angles, lifted) and report. The number of steps is known beforehand:
    ``(settle_s + T + hold_s) / dt``. Past ``deadline`` (a :func:`time.perf_counter` value)
    it stops within :data:`DEADLINE_EVERY` steps and raises :class:`ReplayBudgetError`."""
    servos = servos or Servos()
    if not (np.isfinite(traj.q).all() and np.isfinite(traj.qd).all()):
        bad = int(np.argmax(~np.isfinite(traj.q).reshape(traj.n, -1).all(axis=1)))
        raise ReplayError(
            f"the plan's joint angles are undefined at t = {traj.t[bad]:.4f} s (a foot out of "
            "reach): there is no motion to replay"
        )
    mujoco, m, d = _setup(robot, servos, friction, dt)
    n_steps = round((settle_s + traj.duration + hold_s) / dt)
    t_sim = np.arange(n_steps) * dt - settle_s  # plan time of each step
    predicted = predicted_torques(robot, stance, traj, servos.kp)
    q_ref, qd_ref, tau_ff = _references(robot, stance, traj, t_sim, servos, predicted["min_norm"])
    kp, kd = np.tile(servos.kp, 6), np.tile(servos.kd, 6)
    stall, omega0 = np.tile(robot.tau_stall, 6), np.tile(robot.omega_no_load, 6)
    limit = np.tile(np.minimum(robot.torque_max, robot.tau_stall), 6)
    d.qpos[0:3] = traj.position[0]
    d.qpos[3:7] = _quat(traj.R[0])
    d.qpos[7:] = q_ref[0]
    mujoco.mj_forward(m, d)
    log = {k: np.empty((n_steps, *s)) for k, s in _LOG_SHAPES.items()}
    log["contact"] = np.empty((-(-n_steps // CONTACT_EVERY), 6, 3))
    foot_sites = [m.site(f"{leg}_foot").id for leg in LEG_NAMES]
    foot_index = np.full(m.ngeom, -1)
    for i, leg in enumerate(LEG_NAMES):
        foot_index[m.geom(f"{leg}_foot").id] = i
    f6 = np.zeros(6)
    m.jnt_actfrcrange[1:] = np.stack([-limit, limit], axis=1)
    wall = time.perf_counter()
    for k in range(n_steps):
        if k % DEADLINE_EVERY == 0:
            if deadline is not None and time.perf_counter() > deadline:
                raise ReplayBudgetError(k, n_steps)
            if k and _unstable(mujoco, d):
                raise ReplayError(
                    f"the simulation went unstable by plan time {t_sim[k]:.3f} s (MuJoCo "
                    "met NaN or huge values): lower the servo gains or the physics step"
                )
        q, qd = d.qpos[7:], d.qvel[6:]
        free = kp * (q_ref[k] - q) + kd * (qd_ref[k] - qd) + tau_ff[k]
        if servos.torque_speed:  # the torque-speed line at this speed
            room = np.minimum(limit, stall * np.clip(1 - np.abs(qd) / omega0, 0.0, 1.0))
            m.jnt_actfrcrange[1:, 0], m.jnt_actfrcrange[1:, 1] = -room, room
        d.ctrl[:] = free
        mujoco.mj_step(m, d)
        log["position"][k] = d.qpos[0:3]
        log["quat"][k] = d.qpos[3:7]
        log["omega"][k] = d.qvel[3:6]
        log["feet"][k] = d.site_xpos[foot_sites]
        log["torque"][k] = d.qfrc_actuator[6:]
        log["q"][k] = d.qpos[7:]
        if k % CONTACT_EVERY == 0:  # the contact forces at a coarser rate: they cost most
            log["contact"][k // CONTACT_EVERY] = _foot_forces(mujoco, m, d, foot_index, f6)
    wall = time.perf_counter() - wall
    if _unstable(mujoco, d):
        raise ReplayError(
            "the simulation went unstable (MuJoCo met NaN or huge values): lower the servo "
            "gains or the physics step"
        )
    for rule, tau in predicted.items():
        log[rule] = _on_steps(stance, traj.t, t_sim, tau, np.zeros(18))
    return _report(robot, stance, traj, t_sim, log, limit, n_steps * dt / wall, n_steps)


CONTACT_EVERY = 4  # steps between two records of the feet's contact forces
DEADLINE_EVERY = 100  # steps between two looks at the clock


class ReplayError(Exception):
    """A replay that cannot give a report, with why (an expected outcome: the service turns
    it into a message beside the plan)."""


class ReplayBudgetError(ReplayError):
    """The replay passed its deadline after ``done`` of its ``steps`` steps."""

    def __init__(self, done: int, steps: int) -> None:
        super().__init__(f"the budget ran out after {done} of {steps} physics steps")
        self.done, self.steps = done, steps


_BAD_STATE = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC", "mjWARN_BADCTRL")


def _unstable(mujoco: Any, d: Any) -> bool:
    """Whether MuJoCo met NaN or huge values (it then resets the state and goes on)."""
    return any(d.warning[int(getattr(mujoco.mjtWarning, w))].number > 0 for w in _BAD_STATE)


_LOG_SHAPES = {
    "position": (3,),
    "quat": (4,),
    "omega": (3,),
    "feet": (6, 3),
    "torque": (18,),
    "q": (18,),
}


def predicted_torques(
    robot: Robot, stance: Stance, traj: Trajectory, kp: tuple[float, float, float]
) -> dict[str, np.ndarray]:
    """The plan's joint torques ``(n, m, 3)`` N·m at its samples under both load-sharing rules:
    ``min_norm`` (the verifier's; the plan's own foot forces where it carries them) and
    ``stiffness`` (foot forces weighted by the compliance the servos of stiffness ``kp`` give
    each foot)."""
    from ..kinematics import jacobian
    from ..statics import body_wrench, foot_forces_stiffness, joint_torques, leg_stiffness_world

    J = jacobian(traj.q, robot.link_lengths, robot.eta[stance.leg_index])
    F, M = body_wrench(robot, traj.R, traj.acceleration, traj.omega, traj.omega_dot)
    com = traj.position + traj.R @ robot.com
    K = leg_stiffness_world(J, traj.R, np.asarray(kp, dtype=float))
    forces = foot_forces_stiffness(stance.feet_world, com, K, F, M)
    return {
        "min_norm": trajectory_torques(robot, stance, traj),
        "stiffness": joint_torques(J, traj.R, forces),
    }


def _on_steps(
    stance: Stance, traj_t: np.ndarray, t: np.ndarray, values: np.ndarray, fill: np.ndarray
) -> np.ndarray:
    """Support legs' ``values (n, m, 3)`` on the plan's samples, linearly interpolated at plan
    times ``t`` (held outside [0, T]) into ``(steps, 18)`` columns; other legs ``fill (18,)``."""
    tc = np.clip(t, traj_t[0], traj_t[-1])
    k = np.clip(np.searchsorted(traj_t, tc, side="right") - 1, 0, len(traj_t) - 2)
    w = ((tc - traj_t[k]) / (traj_t[k + 1] - traj_t[k]))[:, None, None]
    out = np.tile(fill, (len(t), 1)).reshape(len(t), 6, 3)
    out[:, list(stance.leg_index)] = (1 - w) * values[k] + w * values[k + 1]
    return out.reshape(len(t), 18)


def _references(
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    t: np.ndarray,
    servos: Servos,
    predicted: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇ and feed-forward torque references ``(steps, 18)`` at plan times ``t`` (q held at
    the ends before 0 and after T, q̇ and the feed-forward zero there)."""
    from ..kinematics import ik

    standing = ik(
        robot.default_feet_world - robot.default_body_position - robot.hip_body,
        robot.link_lengths,
        robot.eta,
    ).q.copy()
    standing[:, 1] += 0.6  # legs in the air: the femur raised
    inside = ((t >= 0) & (t <= traj.t[-1]))[:, None]
    q_ref = _on_steps(stance, traj.t, t, traj.q, standing.ravel())
    qd_ref = inside * _on_steps(stance, traj.t, t, traj.qd, np.zeros(18))
    tau = inside * _on_steps(stance, traj.t, t, predicted, np.zeros(18))
    return q_ref, qd_ref, tau if servos.feedforward else np.zeros_like(tau)


def _foot_forces(mujoco: Any, m: Any, d: Any, foot_index: np.ndarray, f6: np.ndarray) -> np.ndarray:
    """Each foot's contact force on it from the floor, world frame ``(6, 3)`` N
    (``foot_index``: the foot of each geom, −1 for none)."""
    out = np.zeros((6, 3))
    n = d.ncon
    if n == 0:
        return out
    c = d.contact
    local = np.empty((n, 3))
    for i in range(n):
        mujoco.mj_contactForce(m, d, i, f6)
        local[i] = f6[:3]
    world = np.einsum("nji,nj->ni", c.frame[:n].reshape(n, 3, 3), local)  # on geom2
    for geoms, sign in ((c.geom2[:n], 1.0), (c.geom1[:n], -1.0)):
        foot = foot_index[geoms]
        hit = foot >= 0
        np.add.at(out, foot[hit], sign * world[hit])
    return out


def _report(
    robot: Robot,
    stance: Stance,
    traj: Trajectory,
    t: np.ndarray,
    log: dict[str, np.ndarray],
    limit: np.ndarray,
    realtime: float,
    steps: int,
) -> SimReport:
    """The report of one replay from its per-step log (plan times ``t``)."""
    from scipy.spatial.transform import Rotation

    quat = log["quat"]
    R = Rotation.from_quat(np.column_stack([quat[:, 1:], quat[:, :1]])).as_matrix()
    euler = matrix_to_euler(R)
    moving = (t >= 0) & (t <= traj.t[-1])
    after = t > traj.t[-1]
    tc = t[moving]
    plan_euler = np.column_stack([np.interp(tc, traj.t, traj.euler[:, j]) for j in range(3)])
    plan_pos = np.column_stack([np.interp(tc, traj.t, traj.position[:, j]) for j in range(3)])
    # tracking by the rotation between planned and simulated attitude (no Euler wrap-around)
    R_err = np.einsum("nji,njk->nik", euler_to_matrix(plan_euler), R[moving])
    ang_err = np.arccos(np.clip((np.trace(R_err, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))
    pos_err = np.linalg.norm(log["position"][moving] - plan_pos, axis=1)
    omega_world = np.einsum("nij,nj->ni", R, log["omega"])  # the free joint's ω is local
    dt = t[1] - t[0]
    alpha = np.gradient(omega_world, dt, axis=0)
    kernel = np.ones(5) / 5  # five steps
    alpha = np.column_stack([np.convolve(alpha[:, j], kernel, mode="same") for j in range(3)])
    contact = log["contact"]
    tc4 = t[::CONTACT_EVERY]
    settled = log["feet"][np.argmax(t >= 0)]
    feet4 = log["feet"][::CONTACT_EVERY]
    slip_xy = np.linalg.norm(feet4[tc4 >= 0, :, :2] - settled[:, :2], axis=2)
    touching = contact[tc4 >= 0, :, 2] > 1e-6
    fn = np.maximum(contact[..., 2], 1e-12)
    use = np.linalg.norm(contact[..., :2], axis=2) / (robot.friction * fn)
    names = [f"{leg}.{j}" for leg in LEG_NAMES for j in JOINT_NAMES]
    torque = log["torque"][t >= 0]
    ratios = {rule: _peak_ratios(stance, log[rule], log["torque"], moving) for rule in RULES}
    support = [LEG_NAMES.index(leg) for leg in stance.support]
    hold_euler = euler[after] if after.any() else euler[-1:]
    return SimReport(
        euler_rms=float(np.sqrt(np.mean(ang_err**2))),
        euler_max=float(ang_err.max()),
        position_rms=float(np.sqrt(np.mean(pos_err**2))),
        position_max=float(pos_err.max()),
        peak_angular_acceleration=float(np.linalg.norm(alpha[moving], axis=1).max()),
        residual_oscillation=float(np.ptp(hold_euler, axis=0).max()),
        slip={LEG_NAMES[i]: float(slip_xy[:, i][touching[:, i]].max(initial=0.0)) for i in support},
        lift_off={LEG_NAMES[i]: float(1.0 - touching[:, i].mean()) for i in support},
        foot_sink=float(max(0.0, -log["feet"][:, support, 2].min())),  # ground plane z = 0
        peak_torque={n: float(np.abs(torque[:, k]).max()) for k, n in enumerate(names)},
        torque_limit={n: float(limit[k]) for k, n in enumerate(names)},
        saturated=float(np.mean((np.abs(torque) >= 0.999 * limit).any(axis=1))),
        friction_use=float(np.where(contact[..., 2] > 1e-6, use, 0.0)[:, support].max()),
        predicted_over_simulated=ratios["min_norm"],
        stiffness_over_simulated=ratios["stiffness"],
        realtime_factor=realtime,
        steps=steps,
        series={
            "t": t,
            "euler": euler,
            "alpha": alpha,
            "torque": log["torque"],
            "q": log["q"],
            "predicted": log["min_norm"],
            "predicted_stiffness": log["stiffness"],
        },
    )


RULES = ("min_norm", "stiffness")  # the load-sharing rules compared with the simulation


def _peak_ratios(
    stance: Stance, predicted: np.ndarray, simulated: np.ndarray, moving: np.ndarray
) -> dict[str, float]:
    """Per support joint, the predicted peak |τ| over the simulated one during the motion
    (``(steps, 18)`` columns; inf where the simulated joint carries nothing)."""
    out = {}
    for leg in stance.support:
        for j, joint in enumerate(JOINT_NAMES):
            col = 3 * LEG_NAMES.index(leg) + j
            sim_peak = float(np.abs(simulated[moving, col]).max())
            peak = float(np.abs(predicted[moving, col]).max())
            out[f"{leg}.{joint}"] = peak / sim_peak if sim_peak > 0 else math.inf
    return out
