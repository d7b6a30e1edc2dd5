"""Sampled trajectories and the map from body motion to the joint motion of the support legs."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import ClassVar

import numpy as np

from . import engines
from .errors import FieldError
from .kinematics import ik, leg_trig
from .pose import feet_hip_from_pose, joint_rates_and_accelerations
from .robot import JOINT_NAMES, Robot
from .rotations import (
    euler_motion,
    euler_to_matrix,
    matrix_to_euler,
)
from .stance import Stance


@dataclass(frozen=True)
class Trajectory:
    """A sampled posture transition.

    Attributes (n samples, m support legs, world frame unless said otherwise):
        t: ``(n,)`` s, strictly increasing.
        position, velocity, acceleration: ``(n, 3)`` body origin p, ṗ, p̈ (m, m/s, m/s²).
        euler: ``(n, 3)`` posture E = (ψ, θ, φ), rad.
        omega, omega_dot: ``(n, 3)`` world angular velocity and acceleration.
        q, qd, qdd: ``(n, m, 3)`` joint angles, rates and accelerations of the support legs.
        support: names of the m support legs.
        breaks: times (s) where the motion's acceleration may step (a piecewise-smooth time law,
            e.g. TOPP-RA's constant path acceleration per segment); q and q̇ stay continuous
            there. None: smooth throughout. The verifier's consistency check uses them.
        foot_forces: ``(n, m, 3)`` N, world frame: ground reaction forces the plan chose (e.g.
            ``optimal`` with ``min_energy``). The verifier then checks them (balance of the
            Newton–Euler wrench, friction cone) and takes the joint torques from them; None:
            the verifier's minimum-norm distribution of the same wrench.
    """

    support: tuple[str, ...]
    t: np.ndarray = field(repr=False)
    position: np.ndarray = field(repr=False)
    velocity: np.ndarray = field(repr=False)
    acceleration: np.ndarray = field(repr=False)
    euler: np.ndarray = field(repr=False)
    omega: np.ndarray = field(repr=False)
    omega_dot: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    qdd: np.ndarray = field(repr=False)
    breaks: np.ndarray | None = field(default=None, repr=False)
    foot_forces: np.ndarray | None = field(default=None, repr=False)

    BODY: ClassVar[tuple[str, ...]] = (
        "position", "velocity", "acceleration", "euler", "omega", "omega_dot",
    )  # fmt: skip
    JOINTS: ClassVar[tuple[str, ...]] = ("q", "qd", "qdd")

    def __post_init__(self) -> None:
        n, m = len(self.t), len(self.support)
        shapes = {**dict.fromkeys(self.BODY, (n, 3)), **dict.fromkeys(self.JOINTS, (n, m, 3))}
        for name, shape in shapes.items():
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise FieldError(("trajectory", name), f"must be shaped {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if self.foot_forces is not None:
            f = np.asarray(self.foot_forces, dtype=float)
            if f.shape != (n, m, 3):
                raise FieldError(
                    ("trajectory", "foot_forces"), f"must be shaped {(n, m, 3)}, got {f.shape}"
                )
            object.__setattr__(self, "foot_forces", f)
        if n < 1 or np.any(np.diff(self.t) <= 0):
            raise FieldError(("trajectory", "t"), "must be non-empty and strictly increasing")

    def take(self, index: slice | np.ndarray) -> Trajectory:
        """The samples at ``index`` (a slice or an index array along time), foot forces too;
        ``breaks`` are kept."""
        names = ("t", *self.BODY, *self.JOINTS)
        taken = {k: getattr(self, k)[index] for k in names}
        if self.foot_forces is not None:
            taken["foot_forces"] = self.foot_forces[index]
        return replace(self, **taken)

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def joint_names(self) -> list[str]:
        """Full joint names in column order of ``q.reshape(n, -1)``."""
        return [f"{leg}.{j}" for leg in self.support for j in JOINT_NAMES]

    @cached_property
    def R(self) -> np.ndarray:
        """``(n, 3, 3)`` body rotations O_R_C (computed once per trajectory: the verifier and
        the back-ends read it many times)."""
        return euler_to_matrix(self.euler)


_REGULAR_Q = np.array([0.0, 0.0, -np.pi / 2])  # a regular leg (knee at a right angle)


@dataclass(frozen=True)
class MappedMotion:
    """A trajectory built from body motion, with IK reachability per sample and leg."""

    trajectory: Trajectory
    reachable: np.ndarray  # (n, m) bool
    jacobian: np.ndarray  # (n, m, 3, 3) at q (identity where unreachable)


def map_body_motion(
    robot: Robot,
    stance: Stance,
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    R: np.ndarray,
    omega: np.ndarray,
    omega_dot: np.ndarray,
    euler: np.ndarray | None = None,
    *,
    engine: str = "compiled",
) -> MappedMotion:
    """Joint motion of the support legs that keeps the feet planted for the given body motion.

    Body motion arrays are shaped ``(n, 3)`` (world frame), ``R (n, 3, 3)``; ``euler`` gives the
    trajectory's Euler angles where the caller knows them continuously (default: read off R,
    with ψ, φ in (−π, π]). q comes from IK, q̇ from the differential mapping, q̈ from its
    analytic derivative (docs/mathematics.md); NaN where a foot is out of reach (the body
    clearance is left to the verifier, which tests it on every trajectory). ``engine``:
    ``"compiled"`` runs the numba joint pass (:mod:`planners.joint_pass`), ``"numpy"`` the
    numpy one; tests require the same numbers from both.
    """
    q, qd, qdd, reachable, J = joint_motion(
        robot, stance, position, velocity, acceleration, R, omega, omega_dot, engine=engine
    )
    traj = Trajectory(
        support=stance.support,
        t=t,
        position=position,
        velocity=velocity,
        acceleration=acceleration,
        euler=matrix_to_euler(R) if euler is None else euler,
        omega=omega,
        omega_dot=omega_dot,
        q=q,
        qd=qd,
        qdd=qdd,
    )
    return MappedMotion(traj, reachable, J)


_Joints = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def joint_motion(
    robot: Robot, stance: Stance, *motion: np.ndarray, engine: str = "compiled"
) -> _Joints:
    """:func:`map_body_motion`'s arrays without the trajectory around them, for callers that
    only read them (a path's derivatives): for the body ``motion`` (position, velocity,
    acceleration, R, omega, omega_dot as there), q, q̇, q̈ ``(n, m, 3)``, reachable ``(n, m)``
    and the legs' Jacobians ``(n, m, 3, 3)``."""
    joints = _joints_compiled if engines.compiled(engine) else _joints_numpy
    return joints(robot, stance, *motion)


def _joints_compiled(robot: Robot, stance: Stance, *motion: np.ndarray) -> _Joints:
    from .joint_pass import joint_pass

    idx = stance.leg_index
    n, m = len(motion[0]), len(idx)
    P, V, A, R, W, WD = engines.kernel_arrays(*motion)
    feet, hip, eta, L = engines.kernel_arrays(
        stance.feet_world, robot.hip_body[idx], robot.eta[idx], robot.link_lengths
    )
    q, qd, qdd = np.empty((n, m, 3)), np.empty((n, m, 3)), np.empty((n, m, 3))
    J, reason = np.empty((n, m, 3, 3)), np.empty((n, m), dtype=np.int8)
    joint_pass(P, V, A, R, W, WD, feet, hip, eta, L, q, qd, qdd, J, reason)
    return q, qd, qdd, reason == 0, J


def _joints_numpy(robot: Robot, stance: Stance, *motion: np.ndarray) -> _Joints:
    position, velocity, acceleration, R, omega, omega_dot = motion
    idx = stance.leg_index
    hip, eta = robot.hip_body[idx], robot.eta[idx]
    feet_hip = feet_hip_from_pose(position, R, stance.feet_world, hip)
    sol = ik(feet_hip, robot.link_lengths, eta, with_trig=True)
    if sol.jacobian is None or sol.trig is None:
        raise RuntimeError("ik(with_trig=True) returned no Jacobian")
    ok = sol.reachable
    if ok.all():
        J, trig = sol.jacobian, sol.trig
    else:  # solvable everywhere (a regular stand-in leg); the NaN q marks what is unreachable
        J = np.where(ok[..., None, None], sol.jacobian, np.eye(3))
        trig = leg_trig(np.where(ok[..., None], sol.q, _REGULAR_Q), robot.link_lengths)
    qd, qdd = joint_rates_and_accelerations(
        R,
        omega,
        omega_dot,
        velocity,
        acceleration,
        position,
        stance.feet_world,
        robot.link_lengths,
        eta,
        trig=trig,
    )
    if not ok.all():
        qd = np.where(ok[..., None], qd, np.nan)
        qdd = np.where(ok[..., None], qdd, np.nan)
    return sol.q, qd, qdd, ok, J


def map_euler_motion(
    robot: Robot,
    stance: Stance,
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    E: np.ndarray,
    Ed: np.ndarray,
    Edd: np.ndarray,
) -> MappedMotion:
    """:func:`map_body_motion` for a posture given as Euler angles and their rates ``(n, 3)``."""
    R, omega, omega_dot = euler_motion(E, Ed, Edd)
    return map_body_motion(
        robot, stance, t, position, velocity, acceleration, R, omega, omega_dot, E
    )


def warm_up() -> None:
    """Load the compiled joint pass, support torques and Euler kinematics (numba's import, and
    the kernels from its on-disk cache, or compiled into it the first time) so that no request
    pays for them: a worker's warm-up runs this."""
    from .presets import get_preset
    from .statics import support_torques

    robot = get_preset("phantomx")
    stance = Stance.default(robot)
    p, z, R = robot.default_body_position[None], np.zeros((1, 3)), np.eye(3)[None]
    mm = map_body_motion(robot, stance, np.zeros(1), p, z, z, R, z, z)
    support_torques(robot, stance.feet_world, p, R, mm.jacobian, z, z, z)
    euler_motion(z, z, z)  # a batch of one pose: the compiled passes
    euler_to_matrix(z)
