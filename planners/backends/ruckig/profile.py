"""Ruckig's profile in closed form, and the body motion it gives (vectorised over samples)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...planning import PlanningProblem
from ...trajectory import MappedMotion, Trajectory, map_euler_motion


class Profile:
    """Ruckig's per-coordinate profiles in closed form: an optional two-phase brake, then seven
    constant-jerk phases, then rest at the target. Arrays ``(d, k)`` of phase start times,
    jerks and the states (p, v, a) at each phase start."""

    def __init__(
        self,
        t0: np.ndarray,
        j: np.ndarray,
        p: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        duration: float,
    ) -> None:
        self.t0, self.j, self.p, self.v, self.a = t0, j, p, v, a
        self.duration = duration

    @classmethod
    def of(cls, traj: Any, d: int) -> Profile:
        """Ruckig's trajectory ``traj`` of ``d`` coordinates in closed form."""
        profiles = traj.profiles[-1]  # one section: no intermediate waypoints
        if any(t > 0 for pr in profiles for t in pr.brake.t):
            return cls.braking(profiles, d, float(traj.duration))
        return cls.steady(profiles, d, float(traj.duration))

    @classmethod
    def steady(cls, profiles: Any, d: int, duration: float) -> Profile:
        """The profiles without a brake pre-phase (from rest, always): the seven phases and rest,
        read as arrays (:meth:`braking` gives the same, phase by phase)."""
        # one conversion of every coordinate's row: t (7), j (7), p (8), v (8), a (8)
        rows = np.array([[*pr.t, *pr.j, *pr.p, *pr.v, *pr.a] for pr in profiles], dtype=float)
        t0, j, v, a = np.zeros((d, 8)), np.zeros((d, 8)), np.zeros((d, 8)), np.zeros((d, 8))
        np.cumsum(rows[:, :7], axis=1, out=t0[:, 1:])
        j[:, :7] = rows[:, 7:14]
        v[:, :7], a[:, :7] = rows[:, 22:29], rows[:, 30:37]
        return cls(t0, j, rows[:, 14:22], v, a, duration)

    @classmethod
    def braking(cls, profiles: Any, d: int, duration: float) -> Profile:
        """Any profiles, an optional two-phase brake first, phase by phase."""
        rows: list[tuple[list[float], ...]] = []
        for pr in profiles:
            b = pr.brake
            ts: list[float] = []
            js: list[float] = []
            ps: list[float] = []
            vs: list[float] = []
            as_: list[float] = []
            t = 0.0
            for k in range(2):
                if b.t[k] > 0:
                    for arr, val in zip(
                        (ts, js, ps, vs, as_), (t, b.j[k], b.p[k], b.v[k], b.a[k]), strict=True
                    ):
                        arr.append(val)
                    t += b.t[k]
            for k in range(7):
                for arr, val in zip(
                    (ts, js, ps, vs, as_), (t, pr.j[k], pr.p[k], pr.v[k], pr.a[k]), strict=True
                ):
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
        return cls(t0, pad(1, False), pad(2, True), pad(3, False), pad(4, False), duration)

    def lasting(self, T: float) -> Profile:
        """The same motion, time-scaled uniformly to last ``T``: with k = duration / T, times
        ÷ k, velocities × k, accelerations × k², jerks × k³ (from rest, the start stays at rest;
        a moving start's rates would not)."""
        k = self.duration / T
        return Profile(self.t0 / k, self.j * k**3, self.p, self.v * k, self.a * k**2, T)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, ẋ, ẍ ``(n, d)`` at times ``t (n,)``."""
        x, xd, xdd, _ = self.states(t)
        return x, xd, xdd

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """x, ẋ, ẍ and the jerk ``(n, d)`` at times ``t (n,)`` (at a phase boundary, the jerk
        of the phase that starts there)."""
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
        return x.T, xd.T, xdd.T, j.T


class Motion:
    def __init__(self, problem: PlanningProblem, profile: Profile, d: int) -> None:
        self.problem, self.profile, self.d = problem, profile, d

    def __call__(self, t: np.ndarray) -> Trajectory:
        return self.mapped(t).trajectory

    def mapped(self, t: np.ndarray) -> MappedMotion:
        """The joint motion at times ``t (n,)``, with reachability and the legs' Jacobians."""
        x, xd, xdd = self.profile.at(np.asarray(t, dtype=float))
        pr = self.problem
        if self.d == 6:
            p, pd, pdd = x[:, 3:], xd[:, 3:], xdd[:, 3:]
        else:
            p = np.broadcast_to(pr.start.position, (len(t), 3)).copy()
            pd, pdd = np.zeros((len(t), 3)), np.zeros((len(t), 3))
        return map_euler_motion(pr.robot, pr.stance, t, p, pd, pdd, x[:, :3], xd[:, :3], xdd[:, :3])
