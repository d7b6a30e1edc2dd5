"""Test helpers: correct trajectories to plant violations in."""

from __future__ import annotations

import dataclasses

import numpy as np

from planners.paths import PosturePath, quintic_s
from planners.trajectory import Trajectory, map_body_motion


def quintic_trajectory(
    robot, stance, E1, *, T=1.0, dt=0.01, p1=None, E0=(0.0, 0.0, 0.0), kind="euler"
) -> Trajectory:
    p0 = robot.default_body_position
    path = PosturePath(
        p0,
        np.asarray(E0, float),
        p0 if p1 is None else np.asarray(p1, float),
        np.asarray(E1, float),
        kind,
    )
    t = np.linspace(0.0, T, round(T / dt) + 1)
    s, s1, s2, _ = quintic_s(t / T)
    m = path.motion(s, s1 / T, s2 / T**2)
    return map_body_motion(
        robot, stance, t, m.position, m.velocity, m.acceleration, m.R, m.omega, m.omega_dot
    ).trajectory


def with_(traj: Trajectory, **arrays) -> Trajectory:
    """A copy of ``traj`` with some arrays replaced."""
    return dataclasses.replace(traj, **arrays)
