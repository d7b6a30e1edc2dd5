"""Physics replay of a plan (planners.sim): whether the simulator is installed, and a plan's
replay within what is left of a budget (its step count is known before it runs)."""

from __future__ import annotations

import time
from importlib.metadata import PackageNotFoundError, version

import numpy as np
from hexapose_client import models as m

from planners.planning import PlanningProblem, PlanResult
from planners.sim import available
from planners.trajectory import Trajectory

from ..convert import RequestError

STEP_COST_S = 1e-4  # an upper estimate of one physics step with its servo and log, one core
REPORT_S = 0.05  # kept back from the budget for the report and its serialisation
SERIES_MAX = 5_000  # records in a replay's series at most (every k-th physics step beyond)


def require_simulator() -> None:
    """A 422 naming ``simulation`` where the sim extra is not installed."""
    if not available():
        raise RequestError(
            ["simulation"], "the simulator is not installed: pip install -e '.[sim]'", None
        )


def simulator_info() -> m.SimulatorInfo:
    if not available():
        return m.SimulatorInfo(available=False)
    try:
        v = version("mujoco")
    except PackageNotFoundError:  # pragma: no cover - importable without its metadata
        v = None
    return m.SimulatorInfo(available=True, engine="mujoco", version=v)


def _dense(res: PlanResult, dt: float) -> Trajectory | None:
    """The plan at the physics step (its motion sampled exactly), or its output samples."""
    if res.motion is not None and res.duration is not None and res.duration > 0:
        n = max(2, int(np.ceil(res.duration / dt)) + 1)
        return res.motion(np.linspace(0.0, res.duration, n))
    return res.trajectory


def steps_of(spec: m.SimulationSpec, duration: float) -> int:
    return round((spec.settle_s + duration + spec.hold_s) / spec.dt)


def replay_plan(
    problem: PlanningProblem, res: PlanResult, spec: m.SimulationSpec, left_s: float
) -> tuple[m.SimulationReport | None, str]:
    """The replay of a plan's answer, or None and why not: no motion to replay, a replay that
    cannot end within ``left_s`` seconds (refused before it starts, counting
    :data:`STEP_COST_S` a step), or one that ran slower than that and was stopped on time."""
    from planners.sim.replay import ReplayError, Servos, replay

    require_simulator()
    deadline = time.perf_counter() + left_s - REPORT_S
    traj = _dense(res, spec.dt)
    if traj is None:
        return None, f"no motion to replay ({res.status.value})"
    steps = steps_of(spec, traj.duration)
    if steps * STEP_COST_S > left_s:
        return None, (
            f"the replay takes {steps} steps, about {steps * STEP_COST_S:.2f} s, past the "
            f"{max(left_s, 0.0):.2f} s of budget left"
        )
    s = spec.servos
    servos = Servos(tuple(s.kp), tuple(s.kd), tuple(s.armature), s.torque_speed, s.feedforward)  # type: ignore[arg-type]
    try:
        rep = replay(
            problem.robot,
            problem.stance,
            traj,
            servos=servos,
            friction=spec.friction,
            settle_s=spec.settle_s,
            hold_s=spec.hold_s,
            dt=spec.dt,
            deadline=deadline,
        )
    except ReplayError as e:  # stopped at the budget (a loaded machine), or unstable
        return None, str(e)
    fields = {k: getattr(rep, k) for k in m.SimulationReport.model_fields if k != "series"}
    for name in ("predicted_over_simulated", "stiffness_over_simulated"):
        fields[name] = {k: (v if np.isfinite(v) else None) for k, v in getattr(rep, name).items()}
    out = m.SimulationReport(**fields)
    if spec.series:
        every = -(-rep.steps // SERIES_MAX)  # records kept: every k-th step, ≤ SERIES_MAX
        t = rep.series["t"][::every]
        planned = np.column_stack([np.interp(t, traj.t, traj.euler[:, j]) for j in range(3)])
        out.series = m.SimulationSeries(
            times=t.tolist(),
            euler=rep.series["euler"][::every].tolist(),
            planned_euler=planned.tolist(),
            torque=rep.series["torque"][::every].tolist(),
            predicted_torque=rep.series["predicted"][::every].tolist(),
        )
    return out, ""
