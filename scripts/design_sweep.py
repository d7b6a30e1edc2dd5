"""The design sweep of docs/sweeps.md: phantomx-like robots over femur and tibia lengths, each
variant's θ–φ posture-workspace area and the quintic's minimal T to the bench goal, drawn as two
maps into docs/figures/design_sweep.png (and the rows to design_sweep.json beside it).

Run: ``python scripts/design_sweep.py [--workers 2] [--n 9]`` (a LocalCluster of ``--workers``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from planners.sweep import SweepSpec, run

FIG = Path(__file__).resolve().parent.parent / "docs" / "figures"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n", type=int, default=9, help="lengths per link")
    args = ap.parse_args()
    femur = np.linspace(0.055, 0.080, args.n)
    tibia = np.linspace(0.115, 0.150, args.n)
    spec = SweepSpec.model_validate(
        {
            "robots": [
                {"preset": "phantomx", "vary": {"femur": femur.tolist(), "tibia": tibia.tolist()}}
            ],
            "goals": {"list": [np.radians([3.0, 6.0, -7.0]).tolist()]},
            "compute": ["plan", "workspace"],
            "workspace": {"range": 0.4, "num": 41},
            "batch_size": 8,
        }
    )
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None)
    with cluster, Client(cluster) as client:
        rows = run(spec, client)
    area = np.full((args.n, args.n), np.nan)
    T = np.full((args.n, args.n), np.nan)
    for r in rows:
        if r["femur"] is None:  # an invalid variant: its standing feet are out of reach
            continue
        i = int(np.argmin(np.abs(femur - r["femur"])))
        j = int(np.argmin(np.abs(tibia - r["tibia"])))
        if r["kind"] == "workspace" and r["status"] == "ok":
            area[i, j] = r["feasible_area_rad2"]
        if r["kind"] == "plan" and r["status"] == "ok":
            T[i, j] = r["T"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
    ext = [tibia[0] * 1e3, tibia[-1] * 1e3, femur[0] * 1e3, femur[-1] * 1e3]
    for ax, data, title, unit in (
        (axes[0], area, "θ–φ posture-workspace area (|θ|, |φ| ≤ 0.4 rad)", "rad²"),
        (axes[1], T, "quintic's minimal T to (3°, 6°, −7°)", "s"),
    ):
        im = ax.imshow(data, origin="lower", extent=ext, aspect="auto", cmap="viridis")
        ax.set_xlabel("tibia length (mm)")
        ax.set_ylabel("femur length (mm)")
        ax.set_title(title, fontsize=10)
        ax.plot(133.0, 65.0, "r+", ms=12, mew=2)  # phantomx as built
        fig.colorbar(im, ax=ax, label=unit)
    fig.suptitle(
        "phantomx-like robots (red +: phantomx as built); blank: infeasible, the goal "
        "lies outside that robot's workspace"
    )
    FIG.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIG / "design_sweep.png", dpi=110)
    (FIG / "design_sweep.json").write_text(json.dumps(rows, indent=1))
    print(f"wrote {FIG / 'design_sweep.png'} ({len(rows)} rows)")  # noqa: T201


if __name__ == "__main__":
    main()
