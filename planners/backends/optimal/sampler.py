"""The ``optimal`` back-end's motion: the solved NLP read back as an exact function of time."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...planning import PlanningProblem
from ...statics import body_wrench, equilibrium_basis, wrench_about_centroid
from ...trajectory import Trajectory, map_euler_motion
from .layout import Nlp


class Motion:
    """The planned pose, exact between nodes: y cubic per interval (constant jerk) or, with
    acceleration controls, quadratic (constant acceleration; its steps at the nodes declared as
    ``breaks``); x = x0 + B y, joints from the mapping; with min_energy, foot forces
    A⁺ w(t) + N z(t) (z linear)."""

    def __init__(
        self,
        problem: PlanningProblem,
        nlp: Nlp,
        w: np.ndarray,
        x0: np.ndarray,
        B: np.ndarray,
        T_ref: float,
    ) -> None:
        dy, N, o = nlp.n_y, nlp.N, nlp.order
        n_Y = o * dy * (N + 1)
        Y = w[:n_Y].reshape(N + 1, o * dy)
        self.u = w[n_Y : n_Y + dy * N].reshape(N, dy)
        self.y, self.yd = Y[:, :dy], Y[:, dy : 2 * dy]
        self.order = o
        if o == 3:
            self.ydd = Y[:, 2 * dy :]
        else:  # at each node the acceleration of the interval it starts; jerk 0 within
            self.ydd = np.vstack([self.u, self.u[-1:]])
            self.u = np.zeros_like(self.u)
        k = n_Y + dy * N
        self.T = float(w[k]) if nlp.free_time else T_ref
        k += 1 if nlp.free_time else 0
        self.z = w[k:].reshape(N + 1, nlp.n_z) if nlp.n_z else None
        self.problem, self.x0, self.B, self.d, self.N = problem, x0, B, len(x0), N
        # the equilibrium map's factors, once per plan (not per sampling call), with forces only
        if self.z is not None:
            _, self.A_pinv, self.Nmat = equilibrium_basis(problem.stance.feet_world)

    @property
    def n_breaks(self) -> int:
        return self.N - 1 if self.order == 2 else 0

    def __call__(self, t: np.ndarray) -> Trajectory:
        N, h = self.N, self.T / self.N
        k = np.clip((t / h).astype(int), 0, N - 1)
        tau = (t - k * h)[:, None]
        y0, v0, a0, u = self.y[k], self.yd[k], self.ydd[k], self.u[k]
        y = y0 + tau * (v0 + tau * (a0 / 2.0 + tau * u / 6.0))
        yd = v0 + tau * (a0 + tau * u / 2.0)
        ydd = a0 + tau * u
        x, xd, xdd = self.x0 + y @ self.B.T, yd @ self.B.T, ydd @ self.B.T
        pr = self.problem
        n = len(t)
        if self.d == 6:
            p, pd, pdd = x[:, 3:], xd[:, 3:], xdd[:, 3:]
        else:
            p = np.tile(pr.start.position, (n, 1))
            pd = pdd = np.zeros((n, 3))
        traj = map_euler_motion(
            pr.robot, pr.stance, t, p, pd, pdd, x[:, :3], xd[:, :3], xdd[:, :3]
        ).trajectory
        if self.order == 2:
            traj = replace(traj, breaks=h * np.arange(1, N))
        if self.z is None:
            return traj
        feet = pr.stance.feet_world
        R = traj.R
        F, M = body_wrench(pr.robot, R, traj.acceleration, traj.omega, traj.omega_dot)
        w = wrench_about_centroid(feet, traj.position + R @ pr.robot.com, F, M)
        frac = (t / h - k)[:, None]
        z = self.z[k] * (1.0 - frac) + self.z[np.minimum(k + 1, N)] * frac
        f = w @ self.A_pinv.T + z @ self.Nmat.T
        return replace(traj, foot_forces=f.reshape(n, pr.stance.n, 3))
