"""``hexapose sweep SPEC --out results.parquet``: batch plans and design sweeps on dask."""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn
from rich.table import Table

from .common import console, fail


def sweep_cmd(
    spec: Annotated[Path, typer.Argument(help="the sweep's specification, YAML or JSON")],
    out: Annotated[Path, typer.Option(help="Parquet dataset (a folder) to write and resume")],
    scheduler: Annotated[
        str | None, typer.Option(help="a dask scheduler's address, e.g. tcp://host:8786")
    ] = None,
    workers: Annotated[
        int, typer.Option(help="workers of the local cluster (0: in this process, no dask)")
    ] = 2,
) -> None:
    """Run a sweep (docs/sweeps.md): every item's row goes to the Parquet dataset ``--out`` as
    its task completes, so an interrupted sweep continues from the rows already written. A
    ``LocalCluster`` of ``--workers`` processes by default, the given scheduler otherwise."""
    from pydantic import ValidationError

    from planners import sweep
    from planners.sweep import store

    try:
        parsed = sweep.SweepSpec.load(spec)
    except (OSError, ValueError) as e:
        first = e.errors()[0] if isinstance(e, ValidationError) else None
        why = f"{'.'.join(map(str, first['loc']))}: {first['msg']}" if first else str(e)
        fail(f"SPEC: {spec}: {why}")
    if workers < 0:
        fail(f"--workers: must be >= 0 (got {workers})")
    if scheduler is not None and "://" not in scheduler:
        fail(f"--scheduler: an address such as tcp://host:8786 (got {scheduler!r})")
    if out.exists() and not out.is_dir():
        fail(f"--out: a Parquet dataset is a folder; {out} is a file (got {str(out)!r})")
    try:
        done = store.done_ids(out)
        writer = store.Writer(out)
    except OSError as e:
        fail(f"--out: cannot write {out} ({e.strerror or e})")
    total = len(sweep.items(parsed)[0])
    if done:
        console.print(f"resuming: {len(done)} of {total} items already in {out}")
    t0 = time.perf_counter()
    with (
        _client(scheduler, workers) as client,
        Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        ) as progress,
    ):
        task = progress.add_task("sweep", total=total, completed=len(done & _ids(parsed)))

        def on_rows(rows: list[dict[str, Any]]) -> None:
            writer(rows)
            progress.advance(task, len(rows))

        rows = sweep.run(parsed, client, done=done, on_rows=on_rows)
    spent = time.perf_counter() - t0
    counts = Counter(r["status"] for r in rows)
    console.print(f"{len(rows)} new rows in {spent:.1f} s; {len(done) + len(rows)} in {out}")
    table = Table("status", "rows")
    for status, n in sorted(counts.items()):
        table.add_row(status, str(n))
    console.print(table)


def _ids(spec: Any) -> set[str]:
    from planners.sweep import items

    return {it.id for it in items(spec)[0]}


class _NoClient:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _client(scheduler: str | None, workers: int) -> Any:
    if scheduler is None and workers == 0:
        return _NoClient()
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler)
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    return Client(cluster)
