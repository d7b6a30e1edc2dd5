"""Physics replay of plans on a MuJoCo model of the robot (the ``sim`` extra: ``pip install -e
".[sim]"``): :func:`planners.sim.mjcf.robot_mjcf` builds the model, :func:`planners.sim.replay.
replay` runs a plan on it and reports what the body did. Nothing here imports mujoco until it
runs; :func:`available` says whether it can."""

from __future__ import annotations

import importlib.util


def available() -> bool:
    """Whether the simulator (the ``mujoco`` package) is installed."""
    return importlib.util.find_spec("mujoco") is not None


__all__ = ["available"]
