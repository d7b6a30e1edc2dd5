"""The posture workspace Q_N: the poses feasible for every support leg (docs/planning.md).

Q_N is computed **directly**: a pose is feasible when every support foot is reachable, inside its
joint limits and away from singularity, and the CoM projection lies inside the support polygon
with at least the minimum margin. Vectorised over a grid of (ψ, θ, φ) and body translations.

The paper writes ``Q_N = ∩ Q_T`` over stable tripods T ⊂ S. The two agree whenever every support
leg belongs to some stable tripod (tested). When a grounded leg is in no stable tripod (for example
a 4-leg stance whose CoM sits in only one of its triangles, or a CoM offset), the literal
intersection never looks at that leg's joint limits and would call poses feasible that the leg
cannot reach; hexapose therefore uses the direct definition and provides the tripod form only for
comparison (:func:`tripod_intersection`).

Failures are a bitmask per pose (uint64): for canonical leg index i (0..5, order RF RM RR LR LM
LF), bit ``6 i + k`` with k = 0 reach, 1 coxa, 2 femur, 3 tibia limit, 4 body clearance,
5 singularity; bit 36 stability; bit 63 marks cells left unevaluated.
"""

from .grid import (
    BITS_PER_LEG,
    CATEGORIES,
    CODE_DTYPE,
    LEG_BITS,
    STABILITY_BIT,
    UNEVALUATED,
    GridSpec,
    PoseChecker,
    WorkspaceMap,
    binding_category,
    failure_names,
    grid_poses,
    map_workspace,
    warm_up,
)
from .queries import (
    PathLimit,
    PoseFeasibility,
    TripodComparison,
    check_pose,
    max_tilt,
    path_limit,
    tripod_intersection,
)

__all__ = [
    "BITS_PER_LEG",
    "CATEGORIES",
    "CODE_DTYPE",
    "LEG_BITS",
    "STABILITY_BIT",
    "UNEVALUATED",
    "GridSpec",
    "PathLimit",
    "PoseChecker",
    "PoseFeasibility",
    "TripodComparison",
    "WorkspaceMap",
    "binding_category",
    "check_pose",
    "failure_names",
    "grid_poses",
    "map_workspace",
    "max_tilt",
    "path_limit",
    "tripod_intersection",
    "warm_up",
]
