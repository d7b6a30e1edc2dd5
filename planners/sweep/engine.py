"""A sweep's items, run in batches: in this process (a plain loop) or on a dask.distributed
cluster (a ``LocalCluster`` by default), the same rows either way."""

from __future__ import annotations

import hashlib
import itertools
import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .spec import PARAMETERS, RobotSpec, SweepSpec

COLUMNS = (
    "item_id",
    "kind",
    "robot",
    "coxa",
    "femur",
    "tibia",
    "hip_spacing",
    "body_height",
    "mass",
    "stance",
    "yaw",
    "pitch",
    "roll",
    "backend",
    "status",
    "T",
    "binding_limit",
    "binding_joint",
    "min_stability_margin_m",
    "peak_velocity_ratio",
    "feasible_fraction",
    "feasible_area_rad2",
    *(
        f"{axis}_{end}"
        for axis in ("yaw", "pitch", "roll", "x", "y", "z")
        for end in ("min", "max")
    ),
    "ranges_binding",
    "compute_s",
    "attempts",
    "error",
)
RETRIES = 2  # a task that fails is run again this many times before its rows record the error


@dataclass(frozen=True)
class Item:
    """One thing to compute, named by a stable id (a hash of its inputs: resuming skips it)."""

    id: str
    kind: str  # "plan" or "workspace"
    variant: int  # index of its robot variant
    stance: tuple[str, ...] | None
    goal: tuple[float, float, float] | None = None
    backend: str | None = None


@dataclass(frozen=True)
class Batch:
    """Items of one robot variant, run by one task."""

    robot: dict[str, Any] | str  # the description, or why the variant is invalid
    params: dict[str, float]
    items: tuple[Item, ...]
    options: dict[str, Any] = field(default_factory=dict)
    workspace: tuple[float, int] = (0.4, 41)
    ranges: tuple[float, float] = (0.6, 0.1)  # the spans searched: angles (rad), shifts (m)


def variants(spec: SweepSpec) -> list[tuple[dict[str, Any] | str, dict[str, float]]]:
    """Every robot variant: (its description as a dict, or why it is invalid; its parameters)."""
    out = []
    for rs in spec.robots:
        names = list(rs.vary)
        grids = [v.values() if hasattr(v, "values") else list(v) for v in rs.vary.values()]
        for combo in itertools.product(*grids) if names else [()]:
            params = dict(zip(names, map(float, combo), strict=True))
            out.append((_vary(rs, params), params))
    return out


def _vary(rs: RobotSpec, params: dict[str, float]) -> dict[str, Any] | str:
    from ..presets import get_preset
    from ..robot import Robot

    try:
        base = Robot.load(rs.file) if rs.file else get_preset(rs.preset or "")
    except (KeyError, OSError, ValueError) as e:
        return f"robot: {e}"
    d = json.loads(base.model_dump_json())
    for name in ("coxa", "femur", "tibia"):
        if name in params:
            d["links"][name] = params[name]
    if "hip_spacing" in params:
        k = params["hip_spacing"]
        feet = []
        for leg, (fx, fy) in zip(d["legs"], d["standing"]["feet_body_xy"], strict=True):
            hx, hy, hz = leg["hip_body"]
            leg["hip_body"] = [hx * k, hy * k, hz]
            feet.append([fx + hx * (k - 1), fy + hy * (k - 1)])  # each foot moves with its hip
        d["standing"]["feet_body_xy"] = feet
        if d.get("body_outline"):
            d["body_outline"] = [[x * k, y * k] for x, y in d["body_outline"]]
    if "body_height" in params:
        d["standing"]["body_height"] = params["body_height"]
    if "mass" in params:
        k = params["mass"] / d["mass"]
        d["mass"] = params["mass"]
        d["inertia_body"] = [[v * k for v in row] for row in d["inertia_body"]]
    d["name"] = f"{d['name']}-variant"
    try:
        return json.loads(Robot.model_validate(d).model_dump_json())
    except ValueError as e:
        return f"robot variant {params}: {str(e).splitlines()[0]}"


def count(spec: SweepSpec) -> int:
    """How many items the sweep makes, without making them (a goals file counts its rows)."""
    n_variants = 0
    for rs in spec.robots:
        k = 1
        for v in rs.vary.values():
            k *= v.num if hasattr(v, "num") else len(v)
        n_variants += k
    g = spec.goals
    n_goals = (g.grid.yaw.num * g.grid.pitch.num * g.grid.roll.num) if g.grid else 0
    n_goals += (g.random.n if g.random else 0) + (len(g.given) if g.given else 0)
    if g.file is not None:  # the file must be read to count its rows
        n_goals = len(g.postures())
    per_stance = ("plan" in spec.compute) * n_goals * len(spec.backends)
    per_stance += ("workspace" in spec.compute) + ("ranges" in spec.compute)
    return n_variants * len(spec.stances) * per_stance


def _id(*parts: Any) -> str:
    return hashlib.sha1(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]


def items(
    spec: SweepSpec,
) -> tuple[list[Item], list[tuple[dict[str, Any] | str, dict[str, float]]]]:
    """Every item of the sweep, and the robot variants they refer to."""
    vs = variants(spec)
    goals = spec.goals.postures()
    out = []
    for k, (_, params) in enumerate(vs):
        for stance in spec.stances:
            st = tuple(stance) if stance is not None else None
            if "ranges" in spec.compute:
                iid = _id("ranges", k, params, st, spec.ranges.model_dump())
                out.append(Item(iid, "ranges", k, st))
            if "workspace" in spec.compute:
                out.append(
                    Item(
                        _id("workspace", k, params, st, spec.workspace.model_dump()),
                        "workspace",
                        k,
                        st,
                    )
                )
            if "plan" in spec.compute:
                for goal, backend in itertools.product(goals, spec.backends):
                    iid = _id("plan", k, params, st, goal, backend, spec.options)
                    out.append(Item(iid, "plan", k, st, goal, backend))
    return out, vs


def batches(spec: SweepSpec, todo: Iterable[Item], vs: list[Any]) -> list[Batch]:
    """The items grouped by robot variant, ``spec.batch_size`` a task."""
    by_variant: dict[int, list[Item]] = {}
    for it in todo:
        by_variant.setdefault(it.variant, []).append(it)
    out = []
    ws = (spec.workspace.range, spec.workspace.num)
    rs = (spec.ranges.angle, spec.ranges.shift)
    for k, its in sorted(by_variant.items()):
        robot, params = vs[k]
        for i in range(0, len(its), spec.batch_size):
            chunk = tuple(its[i : i + spec.batch_size])
            out.append(Batch(robot, params, chunk, dict(spec.options), ws, rs))
    return out


def run_batch(batch: Batch) -> list[dict[str, Any]]:
    """Rows of one batch (a plain function of plain data: it runs on any worker)."""
    from ..robot import Robot

    if isinstance(batch.robot, str):
        return [
            _row(it, None, batch.params, {"status": "error", "error": batch.robot})
            for it in batch.items
        ]
    robot = Robot.model_validate(batch.robot)
    rows = []
    for it in batch.items:
        t0 = time.perf_counter()
        try:
            out = KINDS[it.kind](robot, it, batch)
        except Exception as e:  # an item's failure is its row, never a lost one
            out = {"status": "error", "error": f"{type(e).__name__}: {e}"}
        out["compute_s"] = time.perf_counter() - t0
        rows.append(_row(it, robot, batch.params, out))
    return rows


def _row(it: Item, robot: Any, params: dict[str, float], out: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(item_id=it.id, kind=it.kind, backend=it.backend, attempts=1)
    row["stance"] = ",".join(it.stance) if it.stance else "all"
    if it.goal is not None:
        row["yaw"], row["pitch"], row["roll"] = it.goal
    if robot is not None:
        row["robot"] = robot.name
        row["coxa"], row["femur"], row["tibia"] = map(float, robot.link_lengths)
        row["body_height"], row["mass"] = robot.standing.body_height, robot.mass
    row["hip_spacing"] = params.get("hip_spacing", 1.0)
    for name in PARAMETERS:
        if name in params and name != "hip_spacing":
            row[name] = params[name]
    row.update(out)
    return row


def _plan(robot: Any, it: Item, batch: Batch) -> dict[str, Any]:
    from ..planning import PlanningProblem, plan
    from ..stance import Stance

    pr = PlanningProblem.create(
        robot,
        it.goal,
        stance=Stance.default(robot, it.stance),
        sample_output=False,
        **batch.options,
    )
    res = plan(pr, it.backend or "quintic")
    out: dict[str, Any] = {"status": res.status.value, "error": None}
    out["T"] = res.duration if res.duration is not None else res.details.get("T")
    binding = (res.details.get("bounds") or {}).get("binding") or {}
    if res.report is not None:
        rep = res.report
        out["min_stability_margin_m"] = (
            rep["stability"].worst.value if rep["stability"].worst else None
        )
        v = rep["joint_velocity"].worst
        out["peak_velocity_ratio"] = v.ratio if v is not None else None
        if not binding:
            rated = [
                c
                for c in rep.checks
                if c.worst is not None
                and c.status != "skipped"
                and c.name
                in (
                    "joint_velocity",
                    "joint_acceleration",
                    "joint_jerk",
                    "joint_torque",
                    "torque_speed",
                )
            ]
            if rated:
                c = max(rated, key=lambda c: c.worst.ratio)  # type: ignore[union-attr]
                binding = {"limit": str(c.name), "joint": c.worst.joint}  # type: ignore[union-attr]
    limit = binding.get("limit")
    if limit in ("velocity", "acceleration", "jerk", "torque"):  # the quintic's bound names
        limit = f"joint_{limit}"
    out["binding_limit"], out["binding_joint"] = limit, binding.get("joint")
    if res.status.value != "ok" and res.message:
        out["error"] = res.message[:500]
    return out


def _workspace(robot: Any, it: Item, batch: Batch) -> dict[str, Any]:
    from ..stance import Stance
    from ..workspace import GridSpec, map_workspace

    rng, num = batch.workspace
    a = np.linspace(-rng, rng, num)
    m = map_workspace(robot, Stance.default(robot, it.stance), GridSpec(np.zeros(1), a, a))
    frac = m.feasible_fraction
    return {"status": "ok", "feasible_fraction": frac, "feasible_area_rad2": frac * (2 * rng) ** 2}


def _ranges(robot: Any, it: Item, batch: Batch) -> dict[str, Any]:
    """Each body axis's feasible interval from the standing pose with the others held, searched
    to ±``span`` (:func:`planners.workspace.ranges.posture_ranges`), and the check, leg and
    joint that bind at each end (``ranges_binding``, JSON)."""
    from ..stance import Stance
    from ..workspace.ranges import posture_ranges

    angle, shift = batch.ranges
    res = posture_ranges(
        robot,
        Stance.default(robot, it.stance),
        robot.default_body_position,
        np.zeros(3),
        spans=np.array([angle] * 3 + [shift] * 3),
    )
    if not res.feasible:
        return {"status": "infeasible", "ranges_binding": json.dumps({"start": res.failures})}
    out: dict[str, Any] = {"status": "ok"}
    binding: dict[str, Any] = {}
    for r in res.ranges:
        out[f"{r.axis}_min"], out[f"{r.axis}_max"] = r.low - r.value, r.high - r.value
        for end, b in (("min", r.low_binding), ("max", r.high_binding)):
            if b is not None:
                binding[f"{r.axis}_{end}"] = {"constraint": b.check, "leg": b.leg, "joint": b.joint}
    out["ranges_binding"] = json.dumps(binding, sort_keys=True)
    return out


KINDS: dict[str, Callable[[Any, Item, Batch], dict[str, Any]]] = {
    "plan": _plan,
    "workspace": _workspace,
    "ranges": _ranges,
}


def failed_rows(batch: Batch, error: str) -> list[dict[str, Any]]:
    """A task that failed every retry: its items' rows say so."""
    return [
        _row(
            it,
            None,
            batch.params,
            {"status": "error", "error": error[:500], "attempts": RETRIES + 1},
        )
        for it in batch.items
    ]


def run(
    spec: SweepSpec,
    client: Any = None,
    *,
    done: set[str] | None = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """The sweep's rows, in item order. ``client``: a ``dask.distributed.Client`` (None: a plain
    loop in this process); ``done``: item ids already computed (resuming: they are skipped);
    ``on_rows``: called with each batch's rows as it completes (progress, writing)."""
    all_items, vs = items(spec)
    todo = [it for it in all_items if not done or it.id not in done]
    rows = run_batches(batches(spec, todo, vs), client, on_rows)
    order = {it.id: k for k, it in enumerate(all_items)}
    return sorted(rows, key=lambda r: order[r["item_id"]])


def run_batches(
    work: list[Batch],
    client: Any = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
) -> list[dict[str, Any]]:
    """Every batch's rows: a plain loop, or tasks on ``client`` (each retried ``RETRIES`` times,
    then its items recorded with the error: never a lost row)."""
    rows: list[dict[str, Any]] = []
    if client is None:
        for b in work:
            got = run_batch(b)
            rows += got
            if on_rows:
                on_rows(got)
        return rows
    from distributed import as_completed

    futures = {client.submit(run_batch, b, retries=RETRIES, pure=False): b for b in work}
    for fut in as_completed(futures):
        try:
            got = fut.result()
        except Exception as e:  # failed after its retries: recorded, not lost
            got = failed_rows(futures[fut], f"{type(e).__name__}: {e}")
        rows += got
        if on_rows:
            on_rows(got)
    return rows
