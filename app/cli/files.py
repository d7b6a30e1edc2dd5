"""Figures and files from a plan: PNG of the joints against their limits, CSV and .npz."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from hexapose_client import models as m

from planners import JOINT_NAMES, Robot

from .common import console, fail, write_file
from .report import binding_mark, title


def figure_from_outcome(out: Any, what: str) -> Any:
    """A :class:`planners.plot.PlanFigure` of an in-process plan (``app.service.PlanOutcome``)."""
    from planners.metrics import trajectory_torques
    from planners.plot import PlanFigure

    traj, problem, resp = out.result.trajectory, out.problem, out.response
    if traj is None:
        return None
    tau = trajectory_torques(problem.robot, problem.stance, traj)
    return PlanFigure(
        traj.t,
        traj.q,
        traj.qd,
        traj.qdd,
        tau,
        traj.support,
        problem.limits,
        title(resp, what),
        binding_mark(resp),
        resp.details.get("phase_plane"),
    )


def figure_from_response(resp: m.PlanResponse, robot: Robot, what: str) -> Any:
    """The same figure from a service's answer (with ``output: both``)."""
    from planners.limits import Limits
    from planners.plot import PlanFigure

    tr = resp.trajectory
    if tr is None or resp.ros is None:
        return None

    def arr(rows: list[list[float | None]]) -> np.ndarray:
        a = np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)
        return a.reshape(len(rows), -1, 3)

    support = tuple(dict.fromkeys(n.split(".")[0] for n in tr.joint_names))
    tau = arr([p.effort for p in resp.ros.points])
    return PlanFigure(
        np.array(tr.times),
        arr(tr.positions),
        arr(tr.velocities),
        arr(tr.accelerations),
        tau,
        support,
        Limits.from_robot(robot),
        title(resp, what),
        binding_mark(resp),
        resp.details.get("phase_plane"),
    )


def joined(a: Any, b: Any, t_r: float, resp2: m.PlanResponse, then: str) -> Any:
    """The first piece up to t_r followed by the second, shifted to start at t_r."""
    if a is None or b is None:
        return b or a
    from planners.plot import PlanFigure

    keep = a.t < t_r - 1e-12
    cat = {
        k: np.concatenate([getattr(a, k)[keep], getattr(b, k)]) for k in ("q", "qd", "qdd", "tau")
    }
    t = np.concatenate([a.t[keep], b.t + t_r])
    name = f"{a.title}; retargeted at {t_r:g} s to {then} ({resp2.backend}: {resp2.status})"
    return PlanFigure(
        t,
        cat["q"],
        cat["qd"],
        cat["qdd"],
        cat["tau"],
        a.support,
        a.limits,
        name,
        (t_r, f"retarget at {t_r:g} s"),
    )


def write_outputs(
    resp: m.PlanResponse, data: Any, plot: Path | None, csv: Path | None, npz: Path | None
) -> None:
    if data is None:
        if plot is not None or csv is not None or npz is not None:
            why = resp.message or resp.status
            console.print(
                f"[yellow]nothing written:[/yellow] the {resp.backend} plan has no trajectory "
                f"({resp.status}: {why})",
                soft_wrap=True,
            )
        return
    if plot is not None:
        from planners.plot import plan_png

        write_file("--plot", plot, plan_png(data))
        console.print(f"wrote {plot}")
    names = [f"{leg}.{j}" for leg in data.support for j in JOINT_NAMES]
    if csv is not None:
        n = len(data.t)
        cols = [data.t[:, None]] + [a.reshape(n, -1) for a in (data.q, data.qd, data.qdd)]
        kinds = ("position_rad", "velocity_rad_s", "acceleration_rad_s2")
        header = ["t_s"] + [f"{nm}.{kind}" for kind in kinds for nm in names]
        try:
            np.savetxt(
                csv,
                np.hstack(cols),
                delimiter=",",
                header=",".join(header),
                comments="",
                fmt="%.10g",
            )
        except OSError as e:
            fail(f"--csv: cannot write {csv} ({e.strerror or e})")
        console.print(f"wrote {csv} ({n} samples; joints in columns, SI units)")
    if npz is not None:
        try:
            np.savez(
                npz,
                t=data.t,
                q=data.q,
                qd=data.qd,
                qdd=data.qdd,
                tau=data.tau,
                support=np.array(data.support),
                joint_names=np.array(names),
            )
        except OSError as e:
            fail(f"--npz: cannot write {npz} ({e.strerror or e})")
        console.print(f"wrote {npz} (t (n,), q/qd/qdd/tau (n, legs, 3), SI units)")
