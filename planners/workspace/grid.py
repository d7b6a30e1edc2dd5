"""The grid kernel of the posture workspace Q_N: failure codes of many poses at once, and maps over
grids of poses (the package docstring says what Q_N is and how failures are coded)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .. import engines
from ..clearance import clearance_fails, leg_extent
from ..engines import kernel_arrays
from ..geometry import inside_distance, signed_margin
from ..limits import Limits
from ..memo import Recent
from ..robot import LEG_NAMES, Robot
from ..rotations import euler_grid_to_matrix
from ..stance import Stance

LEG_BITS = ("reach", "coxa", "femur", "tibia", "clearance", "singularity")
BITS_PER_LEG = len(LEG_BITS)
STABILITY_BIT = 36
UNEVALUATED = np.uint64(1 << 63)  # cells left out when the compute budget ran out
CODE_DTYPE = np.uint64
_BLOCK = 8192  # poses per block: temporaries stay in cache
_COMPILED_BLOCK = 65536  # poses per compiled call (a few ms): the deadline is checked between


def failure_names(code: int) -> list[str]:
    """Names of the failures in a bitmask, e.g. ``["RF.femur", "LM.reach", "stability"]``."""
    names = []
    for i, leg in enumerate(LEG_NAMES):
        for k, what in enumerate(LEG_BITS):
            if code >> (BITS_PER_LEG * i + k) & 1:
                names.append(f"{leg}.{what}")
    if code >> STABILITY_BIT & 1:
        names.append("stability")
    return names


CATEGORIES = ("feasible", *LEG_BITS, "stability", "unevaluated")


def binding_category(codes: np.ndarray) -> np.ndarray:
    """Per pose, the index into :data:`CATEGORIES` of the first failing kind (0 = feasible), in
    the order reach, joint limits (coxa, femur, tibia), body clearance, singularity, stability."""
    codes = np.asarray(codes, dtype=CODE_DTYPE)
    out = np.zeros(codes.shape, dtype=np.int8)
    stab = (codes >> np.uint64(STABILITY_BIT)) & np.uint64(1)
    out[stab.astype(bool)] = CATEGORIES.index("stability")
    for k in reversed(range(BITS_PER_LEG)):
        mask = np.zeros(codes.shape, dtype=bool)
        for i in range(6):
            mask |= ((codes >> np.uint64(BITS_PER_LEG * i + k)) & np.uint64(1)).astype(bool)
        out[mask] = k + 1
    out[(codes & UNEVALUATED) != 0] = CATEGORIES.index("unevaluated")
    return out


class PoseChecker:
    """Vectorised pose feasibility for one robot, stance and set of limits.

    Every test is an algebraic inequality on the hip-frame foot point (x, y, z), with
    r² = x² + y², x' = r − l1, D² = x'² + z², no arctan or arccos:

    - reach: (l2 − l3)² ≤ D² ≤ (l2 + l3)²;
    - body clearance: :func:`planners.clearance.clearance_fails`, with cos θ2 from the same
      intermediates (the function IK uses);
    - tibia: θ3 = arccos(A) − π is monotone in D², so its limits are bounds on D²;
    - coxa and femur: ``cos(θ − mid) ≥ cos(half width)``, multiplied through by r (coxa) or
      D² (femur); equal to the interval test for ranges within (−π, π];
    - singularity: (r / Σl)² (1 − A²) ≥ floor², the square of the verifier's measure.

    ``engine="compiled"`` (the default) runs the numba form of these tests
    (:mod:`planners.workspace.compiled`) wherever :attr:`compiled_applies`, the numpy form
    elsewhere; ``"numpy"`` always runs the numpy form. Tests require the same codes from both and
    compare them against the angle-based verifier.
    """

    def __init__(
        self,
        robot: Robot,
        stance: Stance,
        limits: Limits | None = None,
        engine: str = "compiled",
    ) -> None:
        self.robot, self.stance, self.compiled = robot, stance, engines.compiled(engine)
        self.limits = lim = limits or Limits.from_robot(robot)
        idx = stance.leg_index
        self.eta = robot.eta[idx]
        self.hip = robot.hip_body[idx]
        l1, l2, l3 = (float(v) for v in robot.link_lengths)
        self.l1, self.l2, self.l3 = l1, l2, l3
        lo, hi = lim.q_min[idx], lim.q_max[idx]
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        self.cos_mid, self.sin_mid = np.cos(mid), np.sin(mid)  # (m, 3)
        self.cos_half = np.where(half >= np.pi, -np.inf, np.cos(np.minimum(half, np.pi)))
        # θ3 = arccos(A) − π, A = (l2² + l3² − D²) / (2 l2 l3): θ3 ∈ [lo, hi] ⇔ D² in [d2_lo, d2_hi]
        a_max = np.cos(np.clip(lo[:, 2] + np.pi, 0.0, np.pi))
        a_min = np.cos(np.clip(hi[:, 2] + np.pi, 0.0, np.pi))
        s = l2 * l2 + l3 * l3
        self.d2_lo = np.maximum(s - 2 * l2 * l3 * a_max, (l2 - l3) ** 2)
        self.d2_hi = np.minimum(s - 2 * l2 * l3 * a_min, (l2 + l3) ** 2)
        self.sing2 = (lim.manipulability_floor * (l1 + l2 + l3)) ** 2
        self.hull = stance.hull()
        self.bit_base = (BITS_PER_LEG * idx).astype(CODE_DTYPE)
        self.clear = robot.clearance(idx)
        # (m, 1) columns for the (legs, poses) layout of the kernel
        self.eta_col = self.eta[:, None]
        self.hip_col = [self.hip[:, i, None] for i in range(3)]
        self.cos_mid_col = [self.cos_mid[:, j, None] for j in range(3)]
        self.sin_mid_col = [self.sin_mid[:, j, None] for j in range(3)]
        self.cos_half_col = [self.cos_half[:, j, None] for j in range(3)]
        self.d2_lo_col, self.d2_hi_col = self.d2_lo[:, None], self.d2_hi[:, None]
        self.edges = stance.edges
        self._legs = self._leg_rows()

    @classmethod
    def shared(cls, robot: Robot, stance: Stance, limits: Limits | None = None) -> PoseChecker:
        """A compiled-engine checker for the robot (by identity), the stance and the limits (by
        value), kept for the requests after this one (:data:`SHARED`): its constants cost as
        much as checking a few hundred poses."""
        lim = limits or Limits.from_robot(robot)
        values = (getattr(lim, f.name) for f in fields(lim))
        key: tuple[Any, ...] = (id(robot), stance.support, stance.feet_world.tobytes())
        key += tuple(v.tobytes() if isinstance(v, np.ndarray) else v for v in values)
        return SHARED.get(key, lambda: cls(robot, stance, lim))

    def _leg_rows(self) -> np.ndarray:
        """The per-leg constants as ``(m, 24)`` rows, in the order the compiled kernel reads
        them (:func:`planners.workspace.compiled._leg_tests`)."""
        l1, l2, l3 = self.l1, self.l2, self.l3
        m = len(self.eta)
        shared = [l1, l2, (l2 - l3) ** 2, (l2 + l3) ** 2, l2 * l2 - l3 * l3, l2 * l2 + l3 * l3]
        shared += [0.5 / l2, 0.5 / (l2 * l3), self.sing2]
        cols = [
            self.stance.feet_world,
            self.hip,
            np.asarray(self.eta, float)[:, None],
            self.cos_mid[:, 0:1],
            self.sin_mid[:, 0:1],
            self.cos_half[:, 0:1],
            self.cos_mid[:, 1:2],
            self.sin_mid[:, 1:2],
            self.cos_half[:, 1:2],
            self.d2_lo[:, None],
            self.d2_hi[:, None],
            np.tile(shared, (m, 1)),
        ]
        return np.ascontiguousarray(np.hstack([np.asarray(c, float) for c in cols]))

    @property
    def compiled_applies(self) -> bool:
        """The compiled kernel's case: the body clearance decided by its point test alone
        (:meth:`planners.clearance.BodyClearance.point_test_applies`)."""
        return self.clear.point_test_applies(self.l1)

    def codes(self, p: np.ndarray, R: np.ndarray, deadline: float | None = None) -> np.ndarray:
        """Failure bitmasks for poses ``p (N, 3)``, ``R (N, 3, 3)`` → ``(N,)`` uint64. Past
        ``deadline`` (a ``time.perf_counter()`` value) the remaining cells are UNEVALUATED."""
        out = np.full(len(p), UNEVALUATED, dtype=CODE_DTYPE)
        compiled = self.compiled and self.compiled_applies
        block = _COMPILED_BLOCK if compiled else _BLOCK
        run = self._compiled_block if compiled else self._codes_block
        for s in range(0, len(p), block):
            if deadline is not None and time.perf_counter() > deadline:
                break
            out[s : s + block] = run(p[s : s + block], R[s : s + block])
        return out

    def _compiled_block(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        from . import compiled

        # the stability bit in the kernel where the margin is the edge-line distance (m > 0)
        in_kernel = self.limits.min_stability_margin > 0 and self.edges is not None
        hull = np.array(self.edges if in_kernel else [], dtype=float).reshape(-1, 3)
        out = np.empty(len(p), dtype=CODE_DTYPE)
        cl = self.clear
        p, R, legs, com, outline, a_hip = kernel_arrays(
            p, R, self._legs, self.robot.com, cl.edge_rows, cl.hip_edge
        )
        bits = kernel_arrays(self.bit_base, dtype=CODE_DTYPE)[0]
        floor, radius = float(self.limits.min_stability_margin), float(self.clear.radius)
        compiled.codes(p, R, legs, bits, outline, a_hip, radius, com, hull, floor, out)
        return out if in_kernel else out | self._stability_code(p, R)

    def _codes_block(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        # Arrays are laid out (m legs, N poses) so that every inner loop runs over poses;
        # per-leg constants are (m, 1) columns.
        l1, l2, l3 = self.l1, self.l2, self.l3
        n = len(p)
        Rjin = np.ascontiguousarray(R.transpose(1, 2, 0))  # (3 j, 3 i, N): R[n, j, i]
        # Rᵀ P for all poses in one GEMM, then the per-pose offset Rᵀ p
        if n and np.all(p == p[0]):  # one body position (orientation grids): fold it into GEMM
            v = ((self.stance.feet_world - p[0]) @ Rjin.reshape(3, 3 * n)).reshape(-1, 3, n)
        else:
            v = (self.stance.feet_world @ Rjin.reshape(3, 3 * n)).reshape(-1, 3, n)
            v -= (Rjin * p.T[:, None, :]).sum(axis=0)  # Rᵀ p, (3, N)
        x = v[:, 0] - self.hip_col[0]
        y = v[:, 1] - self.hip_col[1]
        z = v[:, 2] - self.hip_col[2]
        ex = self.eta_col * x
        r2 = x * x + y * y
        r = np.sqrt(r2)
        xp = r - l1
        D2 = xp * xp + z * z
        bad_reach = (D2 > (l2 + l3) ** 2) | (D2 < (l2 - l3) ** 2)
        cm, sm, ch = self.cos_mid_col, self.sin_mid_col, self.cos_half_col
        bad_coxa = ex * cm[0] + y * sm[0] < ch[0] * r
        BD = (l2 * l2 - l3 * l3 + D2) * (0.5 / l2)  # D cos β
        sbD = np.sqrt(np.maximum(D2 - BD * BD, 0.0))  # D sin β
        # D² cos(θ2 − mid) with θ2 = atan2(z, x') + β
        cos2 = xp * (BD * cm[1] + sbD * sm[1]) + z * (BD * sm[1] - sbD * cm[1])
        bad_femur = cos2 < ch[1] * D2
        bad_tibia = (D2 < self.d2_lo_col) | (D2 > self.d2_hi_col)
        cl = self.clear
        with np.errstate(divide="ignore", invalid="ignore"):  # r = 0 or D = 0: IK flags those
            inv_r = 1.0 / r
            c2 = (xp * BD - z * sbD) / D2  # cos θ2 = (x' D cos β − z D sin β) / D²
            d_near, d_far = leg_extent(r, c2, self.robot.link_lengths)
            bad_clear = clearance_fails(
                x * inv_r,
                y * inv_r,
                d_near,
                d_far,
                self.hip_col[0],
                self.hip_col[1],
                cl.edges,
                cl.radius,
                l1,
            )
        A = (l2 * l2 + l3 * l3 - D2) * (0.5 / (l2 * l3))
        bad_sing = r2 * (1.0 - A * A) < self.sing2
        leg_code = (
            bad_coxa.view(np.uint8) << 1
            | bad_femur.view(np.uint8) << 2
            | bad_tibia.view(np.uint8) << 3
            | bad_clear.view(np.uint8) << 4
            | bad_sing.view(np.uint8) << 5
        )
        # as in IK: an unreachable leg has no angles to check
        leg_code = np.where(bad_reach, np.uint8(1), leg_code).astype(CODE_DTYPE)
        code = np.zeros(n, dtype=CODE_DTYPE)
        for k, base in enumerate(self.bit_base):
            code |= leg_code[k] << base
        return code | self._stability_code(p, R)

    def _stability_code(self, p: np.ndarray, R: np.ndarray) -> np.ndarray:
        com = p + R @ self.robot.com if np.any(self.robot.com) else p
        stable = self._margin(com[:, 0], com[:, 1]) >= self.limits.min_stability_margin
        return (~stable).astype(CODE_DTYPE) << np.uint64(STABILITY_BIT)

    def _margin(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        if self.limits.min_stability_margin > 0 and self.edges is not None:
            return inside_distance(x, y, self.edges)  # same verdict as the margin when m > 0
        return signed_margin(np.stack([x, y], axis=-1), self.hull)


SHARED: Recent[PoseChecker] = Recent(64)  # each holds its robot: an id stays its robot's


@dataclass(frozen=True)
class GridSpec:
    """Axes of a workspace grid. Angles in rad; translations in m, relative to ``base_position``
    (default: the robot's standing body position)."""

    yaw: np.ndarray
    pitch: np.ndarray
    roll: np.ndarray
    dx: np.ndarray = field(default_factory=lambda: np.zeros(1))
    dy: np.ndarray = field(default_factory=lambda: np.zeros(1))
    dz: np.ndarray = field(default_factory=lambda: np.zeros(1))
    base_position: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(np.atleast_1d(a)) for a in self.axes)

    @property
    def axes(self) -> tuple[np.ndarray, ...]:
        return tuple(
            np.atleast_1d(np.asarray(a, dtype=float))
            for a in (self.dx, self.dy, self.dz, self.yaw, self.pitch, self.roll)
        )

    @property
    def size(self) -> int:
        return math.prod(self.shape)


@dataclass(frozen=True)
class WorkspaceMap:
    """Feasibility over a grid shaped ``(n_dx, n_dy, n_dz, n_yaw, n_pitch, n_roll)``."""

    grid: GridSpec
    codes: np.ndarray = field(repr=False)  # uint64 failure bitmasks

    @property
    def mask(self) -> np.ndarray:
        """Feasible cells (bool, grid-shaped)."""
        return self.codes == 0

    @property
    def complete(self) -> bool:
        """False when the compute budget ran out before every cell was evaluated."""
        return not bool(np.any(self.codes & UNEVALUATED))

    @property
    def evaluated_fraction(self) -> float:
        return float(np.mean((self.codes & UNEVALUATED) == 0))

    @property
    def feasible_fraction(self) -> float:
        """Share of feasible cells among those evaluated."""
        evaluated = (self.codes & UNEVALUATED) == 0
        return float(self.mask.sum() / evaluated.sum()) if evaluated.any() else 0.0

    def failure_counts(self) -> dict[str, int]:
        """How many cells fail each constraint (a cell may fail several)."""
        counts: dict[str, int] = {}
        flat = self.codes.ravel()
        flat = flat[(flat & UNEVALUATED) == 0]
        for i, leg in enumerate(LEG_NAMES):
            for k, what in enumerate(LEG_BITS):
                n = int(((flat >> np.uint64(BITS_PER_LEG * i + k)) & np.uint64(1)).sum())
                if n:
                    counts[f"{leg}.{what}"] = n
        n = int(((flat >> np.uint64(STABILITY_BIT)) & np.uint64(1)).sum())
        if n:
            counts["stability"] = n
        return counts

    def binding(self) -> np.ndarray:
        """Grid-shaped index into :data:`CATEGORIES` (see :func:`binding_category`)."""
        return binding_category(self.codes)


def grid_poses(robot: Robot, grid: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    """All poses of a grid: ``p (N, 3)``, ``R (N, 3, 3)`` in C order of :attr:`GridSpec.shape`."""
    dx, dy, dz, yaw, pitch, roll = grid.axes
    base = robot.default_body_position if grid.base_position is None else grid.base_position
    R_E = euler_grid_to_matrix(yaw, pitch, roll).reshape(-1, 3, 3)
    T = np.stack(np.meshgrid(dx, dy, dz, indexing="ij"), axis=-1).reshape(-1, 3)
    R = R_E if len(T) == 1 else np.broadcast_to(R_E, (len(T), *R_E.shape)).reshape(-1, 3, 3)
    p = np.repeat(np.asarray(base, dtype=float) + T, len(R_E), axis=0)
    return p, R


def map_workspace(
    robot: Robot,
    stance: Stance,
    grid: GridSpec,
    limits: Limits | None = None,
    deadline: float | None = None,
    engine: str = "compiled",
) -> WorkspaceMap:
    """Q_N over ``grid`` (direct definition); see :attr:`WorkspaceMap.complete` for budgets and
    :class:`PoseChecker` for ``engine``."""
    p, R = grid_poses(robot, grid)
    codes = PoseChecker(robot, stance, limits, engine).codes(p, R, deadline)
    return WorkspaceMap(grid, codes.reshape(grid.shape))


def warm_up() -> None:
    """Load the compiled kernel (numba's import, and its functions from the on-disk cache, or
    compiled into it the first time) so that no request pays for it: a worker's warm-up runs
    this."""
    from ..presets import get_preset

    robot = get_preset("phantomx")
    checker = PoseChecker(robot, Stance.default(robot))
    checker.codes(robot.default_body_position[None], np.eye(3)[None])
