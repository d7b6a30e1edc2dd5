"""Back-end ``ruckig``: jerk-limited, time-optimal posture transitions from any start state.

Ruckig plans in posture space: x = (ψ, θ, φ), plus (x, y, z) of the body when it translates
(the goal moves it or the start has a translational rate), from the request's start state —
pose, rates, accelerations (ω and ω̇ become Euler rates Ė, Ë) — to the goal **at rest** (the
API's goal is a pose; goal rates are not taken). A start at rest uses phase synchronisation,
so every posture coordinate moves in proportion and the body follows the same straight
(Euler-linear) path as the other back-ends; a moving start uses time synchronisation, so the
path may curve or overshoot — the shared verifier checks every sample, and a plan that leaves
the workspace is reported with the leg, joint and instant.

**Posture-space limits from the joint limits.** With the straight segment from start to goal
sampled at 11 poses, J_x = ∂q/∂x (the joint rates of unit posture rates, from the analytic
differential mapping), and weights w_i = |x_goal,i − x_start,i| + 0.6 s · |ẋ_start,i| (floored at
1e-6 of the largest): each coordinate's velocity, acceleration and jerk limit is c · w_i with

    c_v = min_j v_j / S_j,   c_a = 0.8 · min_j a_j / S_j,   c_j = 0.7 · min_j j_j / S_j,
    S_j = max over the samples of Σ_i |J_x,ji| w_i

(v_j from the velocity limit and the torque-speed line at the largest quasi-static torque on
the segment; the 20 % and 30 % reserves leave room for the velocity-product terms of q̈ and q⃛).
The result is then checked in joint space on the verifier's grid and each posture limit scaled
by the share of its joint limit used — down past a limit, up while every limit has room — until
the binding joint limit is used to 98 % (at most 8 rounds; the fastest plan within every limit is
kept; ``details`` gives the scale and rounds). A joint jerk limit applies where the request or
robot gives one; without one the default is a_max / 0.05 s per joint (the acceleration limit
reached in 50 ms), stated in ``details.jerk_limit``.

Ruckig's intermediate-waypoint feature is never used: in the community build it sends the
waypoints to a remote service. Only ``Ruckig.calculate`` for one target state runs, offline.
The profile is evaluated in closed form (7 constant-jerk phases per coordinate, after its
brake pre-phase when the start exceeds the limits), vectorised over samples.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any, ClassVar

import numpy as np

from ..limits import Limits
from ..planning import BackendInfo, BackendOutput, PlanningProblem, Status, verification_grid
from ..trajectory import Trajectory, map_euler_motion
from ._common import start_euler_rates

START_WEIGHT_S = 0.6  # s: how much a start rate weighs against the distance to go
N_REGION = 11  # poses sampled on the straight segment to derive posture-space limits
MAX_ROUNDS = 8
MARGIN = 1e-3  # relative, added to each measured ratio when scaling
USE_TARGET = 0.98  # stop once the binding joint limit is used to this share
DEFAULT_JERK_RAMP_S = 0.05  # no jerk limit given: a_max reached in 50 ms
RESERVE = {"acceleration": 0.8, "jerk": 0.7}
MIN_T = 1e-3  # s


class RuckigBackend:
    info: ClassVar[BackendInfo] = BackendInfo(
        name="ruckig",
        summary="jerk-limited, time-optimal (Ruckig) in posture space from any start state; "
        "phase-synchronised straight path from rest",
        moving_start=True,
        paths=("euler",),
    )

    def solve(self, problem: PlanningProblem, deadline: float) -> BackendOutput:
        import ruckig  # only here: the back-end that needs it

        st, g, lim, opt = problem.start, problem.goal, problem.limits, problem.options
        Ed0, Edd0 = start_euler_rates(problem)
        translate = bool(
            np.any(g.position != st.position) or np.any(st.velocity) or np.any(st.acceleration)
        )
        x0 = np.concatenate([st.euler, st.position]) if translate else st.euler.copy()
        v0 = np.concatenate([Ed0, st.velocity]) if translate else Ed0
        a0 = np.concatenate([Edd0, st.acceleration]) if translate else Edd0
        x1 = np.concatenate([g.euler, g.position]) if translate else g.euler.copy()
        d = len(x0)
        jerk_given = bool(np.isfinite(lim.jerk).all())
        jerk = lim.jerk if jerk_given else lim.acceleration / DEFAULT_JERK_RAMP_S
        details: dict[str, Any] = {
            "dofs": ["yaw", "pitch", "roll", "x", "y", "z"][:d],
            "synchronization": "phase" if st.at_rest else "time",
            "jerk_limit": {
                "rad_s3": jerk.tolist(),
                "source": "limits" if jerk_given else
                f"default: acceleration limit / {DEFAULT_JERK_RAMP_S} s (none given)",
            },
        }  # fmt: skip
        if st.at_rest and not np.any(x1 - x0):
            T = opt.duration if opt.duration is not None else max(opt.dt, opt.min_duration)
            details.update(T=T, null_move=True)
            hold = _Profile.hold(x0, T)
            return BackendOutput(Status.OK, details=details, motion=_Motion(problem, hold, d),
                                 duration=T)  # fmt: skip
        base = _posture_limits(problem, x0, v0, x1, d, jerk)
        details["posture_limits"] = {k: v.tolist() for k, v in base.items()}
        scale = {"velocity": 1.0, "acceleration": 1.0, "jerk": 1.0}
        rounds: list[dict[str, Any]] = []
        otg, inp = ruckig.Ruckig(d), ruckig.InputParameter(d)
        inp.current_position, inp.current_velocity = x0.tolist(), v0.tolist()
        inp.current_acceleration = a0.tolist()
        inp.target_position = x1.tolist()
        inp.target_velocity, inp.target_acceleration = [0.0] * d, [0.0] * d
        inp.synchronization = (
            ruckig.Synchronization.Phase if st.at_rest else ruckig.Synchronization.Time
        )
        if opt.duration is not None:
            inp.minimum_duration = opt.duration
        else:  # a tiny move still takes the shortest duration planned (as the quintic's)
            inp.minimum_duration = max(opt.min_duration, MIN_T)
        best: tuple[_Profile, dict[str, float]] | None = None
        while len(rounds) < MAX_ROUNDS:
            if time.perf_counter() > deadline:
                if best is not None:
                    break
                return BackendOutput(Status.BUDGET_EXCEEDED, None,
                                     f"budget ran out after {len(rounds)} scaling rounds",
                                     {**details, "rounds": rounds})  # fmt: skip
            inp.max_velocity = (base["velocity"] * scale["velocity"]).tolist()
            inp.max_acceleration = (base["acceleration"] * scale["acceleration"]).tolist()
            inp.max_jerk = (base["jerk"] * scale["jerk"]).tolist()
            traj = ruckig.Trajectory(d)
            try:
                result = otg.calculate(inp, traj)
            except ruckig.RuckigError as e:  # invalid input, named by ruckig
                return BackendOutput(Status.SOLVER_FAILED, None, f"ruckig refused the input: {e}",
                                     {**details, "rounds": rounds})  # fmt: skip
            except ValueError as e:  # a result code missing from the Python enum
                return BackendOutput(Status.SOLVER_FAILED, None,
                                     f"ruckig returned a result code unknown to its Python "
                                     f"binding: {e}", {**details, "rounds": rounds})  # fmt: skip
            if result not in (ruckig.Result.Working, ruckig.Result.Finished):
                return BackendOutput(Status.SOLVER_FAILED, None, f"ruckig: {result.name}",
                                     {**details, "rounds": rounds})  # fmt: skip
            profile = _Profile.of(traj, d)
            ratios = _rate_ratios(problem, profile, d)
            if ratios is None:  # a foot out of reach somewhere: no scale helps, the verifier
                best = (profile, dict(scale))  # will name the leg and the instant
                rounds.append({"T": profile.duration, "scale": dict(scale), "ratios": None})
                break
            rounds.append({"T": profile.duration, "scale": dict(scale), "ratios": ratios})
            worst = max(ratios.values())
            if worst <= 1.0:
                if best is None or profile.duration < best[0].duration:
                    best = (profile, dict(scale))
                if worst >= USE_TARGET:
                    break
            # over a limit: scale that limit down by its overshoot; all within: scale each up
            # towards its own limit (bounded rounds keep the best plan within every limit)
            for name, r in ratios.items():
                if r > 1.0 or worst <= 1.0:
                    scale[name] /= max(r, 1e-3) * (1.0 + MARGIN)
        if best is None:
            return BackendOutput(Status.SOLVER_FAILED, None,
                                 f"a joint limit was still exceeded after {MAX_ROUNDS} rounds of "
                                 "scaling the posture limits",
                                 {**details, "rounds": rounds})  # fmt: skip
        profile, scale = best
        details.update(T=profile.duration, rounds=len(rounds), round_log=rounds, scale=scale)
        if opt.duration is not None and profile.duration > opt.duration * (1 + 1e-9):
            details["min_feasible_T"] = profile.duration
            return BackendOutput(Status.INFEASIBLE, None,
                                 f"T = {opt.duration:.4f} s is shorter than the jerk-limited "
                                 f"minimum {profile.duration:.4f} s", details)  # fmt: skip
        return BackendOutput(Status.OK, details=details, motion=_Motion(problem, profile, d),
                             duration=profile.duration)  # fmt: skip


class _Profile:
    """Ruckig's per-coordinate profiles in closed form: an optional two-phase brake, then seven
    constant-jerk phases, then rest at the target. Arrays ``(d, k)`` of phase start times,
    jerks and the states (p, v, a) at each phase start."""

    def __init__(self, t0: np.ndarray, j: np.ndarray, p: np.ndarray, v: np.ndarray,
                 a: np.ndarray, duration: float) -> None:  # fmt: skip
        self.t0, self.j, self.p, self.v, self.a = t0, j, p, v, a
        self.duration = duration

    @classmethod
    def of(cls, traj: Any, d: int) -> _Profile:
        rows: list[tuple[list[float], ...]] = []
        for pr in traj.profiles[-1]:  # one section: no intermediate waypoints
            b = pr.brake
            ts: list[float] = []
            js: list[float] = []
            ps: list[float] = []
            vs: list[float] = []
            as_: list[float] = []
            t = 0.0
            for k in range(2):
                if b.t[k] > 0:
                    for arr, val in zip((ts, js, ps, vs, as_), (t, b.j[k], b.p[k], b.v[k], b.a[k]),
                                        strict=True):  # fmt: skip
                        arr.append(val)
                    t += b.t[k]
            for k in range(7):
                for arr, val in zip((ts, js, ps, vs, as_), (t, pr.j[k], pr.p[k], pr.v[k], pr.a[k]),
                                    strict=True):  # fmt: skip
                    arr.append(val)
                t += pr.t[k]
            for arr, val in zip((ts, js, ps, vs, as_), (t, 0.0, pr.p[7], 0.0, 0.0), strict=True):
                arr.append(val)
            rows.append((ts, js, ps, vs, as_))
        width = max(len(r[0]) for r in rows)

        def pad(i: int, fill_last: bool) -> np.ndarray:
            out = np.empty((d, width))
            for k, r in enumerate(rows):
                vals = r[i]
                out[k, : len(vals)] = vals
                out[k, len(vals) :] = vals[-1] if fill_last else 0.0
            return out

        t0 = pad(0, True)
        return cls(t0, pad(1, False), pad(2, True), pad(3, False), pad(4, False),
                   float(traj.duration))  # fmt: skip

    @classmethod
    def hold(cls, x: np.ndarray, T: float) -> _Profile:
        z = np.zeros((len(x), 1))
        return cls(z, z, x[:, None].copy(), z, z, T)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, ẋ, ẍ ``(n, d)`` at times ``t (n,)``."""
        rows = np.arange(self.t0.shape[0])[:, None]
        k = np.empty((self.t0.shape[0], len(t)), dtype=np.intp)
        for i in range(self.t0.shape[0]):  # per coordinate (≤ 6), vectorised over samples
            k[i] = np.searchsorted(self.t0[i], t, side="right") - 1
        k = np.clip(k, 0, self.t0.shape[1] - 1)
        tau = np.maximum(t[None, :] - self.t0[rows, k], 0.0)
        j, a, v, p = self.j[rows, k], self.a[rows, k], self.v[rows, k], self.p[rows, k]
        x = p + tau * (v + tau * (a / 2.0 + tau * j / 6.0))
        xd = v + tau * (a + tau * j / 2.0)
        xdd = a + tau * j
        return x.T, xd.T, xdd.T


class _Motion:
    def __init__(self, problem: PlanningProblem, profile: _Profile, d: int) -> None:
        self.problem, self.profile, self.d = problem, profile, d

    def __call__(self, t: np.ndarray) -> Trajectory:
        x, xd, xdd = self.profile.at(np.asarray(t, dtype=float))
        pr = self.problem
        if self.d == 6:
            p, pd, pdd = x[:, 3:], xd[:, 3:], xdd[:, 3:]
        else:
            p = np.broadcast_to(pr.start.position, (len(t), 3)).copy()
            pd, pdd = np.zeros((len(t), 3)), np.zeros((len(t), 3))
        return map_euler_motion(pr.robot, pr.stance, t, p, pd, pdd, x[:, :3], xd[:, :3],
                                xdd[:, :3]).trajectory  # fmt: skip


def _unit_rates(problem: PlanningProblem, x: np.ndarray, d: int) -> np.ndarray:
    """J_x at poses ``x (k, d)``: joint rates ``(k, d, m·3)`` for unit rate of each coordinate."""
    k = len(x)
    E = np.repeat(x[:, :3], d, axis=0)
    p = np.repeat(x[:, 3:], d, axis=0) if d == 6 else np.tile(problem.start.position, (k * d, 1))
    unit = np.tile(np.eye(d), (k, 1))  # (k·d, d)
    Ed = unit[:, :3]
    pd = unit[:, 3:] if d == 6 else np.zeros((k * d, 3))
    z = np.zeros((k * d, 3))
    traj = map_euler_motion(problem.robot, problem.stance, np.arange(k * d, dtype=float), p, pd,
                            z, E, Ed, z).trajectory  # fmt: skip
    return traj.qd.reshape(k, d, -1)


def _posture_limits(
    problem: PlanningProblem, x0: np.ndarray, v0: np.ndarray, x1: np.ndarray, d: int,
    jerk: np.ndarray,
) -> dict[str, np.ndarray]:  # fmt: skip
    """Velocity, acceleration and jerk limits per posture coordinate (module docstring)."""
    lim: Limits = problem.limits
    w = np.abs(x1 - x0) + START_WEIGHT_S * np.abs(v0)
    w = np.maximum(w, 1e-6 * max(float(w.max()), 1e-12))
    s = np.linspace(0.0, 1.0, N_REGION)[:, None]
    Jx = _unit_rates(problem, x0 + (x1 - x0) * s, d)  # (k, d, dof)
    with np.errstate(invalid="ignore"):
        S = np.nanmax(np.einsum("kdj,d->kj", np.abs(Jx), w), axis=0)  # (dof,)
    m = problem.stance.n
    v_joint = np.tile(lim.velocity, m)
    if np.isfinite(lim.omega_no_load).any():
        tau = _region_torques(problem, x0, x1, d)
        cap = np.tile(lim.omega_no_load, m) * (1.0 - tau / np.tile(lim.tau_stall, m))
        v_joint = np.minimum(v_joint, np.maximum(cap, 1e-9))
    S = np.where(np.isfinite(S) & (S > 0), S, np.inf)
    c_v = float(np.min(v_joint / S))
    c_a = RESERVE["acceleration"] * float(np.min(np.tile(lim.acceleration, m) / S))
    c_j = RESERVE["jerk"] * float(np.min(np.tile(jerk, m) / S))
    if not all(math.isfinite(c) and c > 0 for c in (c_v, c_a, c_j)):
        c_v, c_a, c_j = 1.0, 1.0, 1.0  # nothing moves a joint: any limit will do
    return {"velocity": c_v * w, "acceleration": c_a * w, "jerk": c_j * w}


def _region_torques(problem: PlanningProblem, x0: np.ndarray, x1: np.ndarray, d: int) -> np.ndarray:
    """Largest quasi-static |τ| per joint ``(dof,)`` over the straight segment."""
    from ..metrics import trajectory_torques

    s = np.linspace(0.0, 1.0, N_REGION)[:, None]
    x = x0 + (x1 - x0) * s
    z = np.zeros((N_REGION, 3))
    p = x[:, 3:] if d == 6 else np.tile(problem.start.position, (N_REGION, 1))
    traj = map_euler_motion(problem.robot, problem.stance, np.arange(N_REGION, dtype=float), p,
                            z, z, x[:, :3], z, z).trajectory  # fmt: skip
    tau = np.abs(trajectory_torques(problem.robot, problem.stance, traj))
    return np.nanmax(tau.reshape(N_REGION, -1), axis=0)


def _rate_ratios(problem: PlanningProblem, profile: _Profile, d: int) -> dict[str, float] | None:
    """Worst share used of the joint velocity, acceleration and jerk limits on the verifier's
    grid; None when a foot is out of reach somewhere (the joint motion is undefined there).

    The torque-speed line counts against the velocity scale. The torque limit counts against
    the acceleration scale as the share its dynamic part uses of the room left at rest,
    (|τ| − |τ0|) / (τ_max − |τ0|) (τ0: the torque at rest at the same pose), which is ≤ 1
    exactly when |τ| ≤ τ_max and scales with the body's accelerations."""
    from ..metrics import trajectory_torques

    lim = problem.limits
    t = verification_grid(profile.duration)
    traj = _Motion(problem, profile, d)(t)
    m = problem.stance.n
    qd, qdd = traj.qd.reshape(len(t), -1), traj.qdd.reshape(len(t), -1)
    if not (np.isfinite(qd).all() and np.isfinite(qdd).all()):
        return None
    ratios = {
        "velocity": float(np.max(np.abs(qd) / np.tile(lim.velocity, m))),
        "acceleration": float(np.max(np.abs(qdd) / np.tile(lim.acceleration, m))),
    }
    jerk_lim = lim.jerk if np.isfinite(lim.jerk).all() else lim.acceleration / DEFAULT_JERK_RAMP_S
    jk = np.gradient(qdd, t, axis=0, edge_order=2)  # as the verifier
    ratios["jerk"] = float(np.nanmax(np.abs(jk) / np.tile(jerk_lim, m)))
    tau = np.abs(trajectory_torques(problem.robot, problem.stance, traj)).reshape(len(t), -1)
    if np.isfinite(lim.torque).any():
        z = np.zeros_like(traj.acceleration)
        rest = replace(traj, acceleration=z, omega=z, omega_dot=z)
        tau0 = np.abs(trajectory_torques(problem.robot, problem.stance, rest)).reshape(len(t), -1)
        room = np.tile(lim.torque, m) - tau0
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(room > 0, np.maximum(tau - tau0, 0.0) / room, np.inf)
        ratios["acceleration"] = max(ratios["acceleration"], float(np.nanmax(share)))
    if np.isfinite(lim.omega_no_load).any():
        cap = np.tile(lim.tau_stall, m) * (1.0 - np.abs(qd) / np.tile(lim.omega_no_load, m))
        with np.errstate(divide="ignore", invalid="ignore"):
            ts = float(np.nanmax(np.where(cap > 0, tau / cap, np.inf)))
        ratios["velocity"] = max(ratios["velocity"], ts)
    return {k: (v if math.isfinite(v) else 1e9) for k, v in ratios.items()}
