"""Sweep results on disk: a Parquet dataset (a folder of part files, one per completed task), so
an interrupted sweep continues from the rows already written."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

from .engine import COLUMNS

_TEXT = {
    "item_id",
    "kind",
    "robot",
    "stance",
    "backend",
    "status",
    "binding_limit",
    "binding_joint",
    "error",
}


def _schema() -> Any:
    import pyarrow as pa

    return pa.schema(
        [
            (c, pa.string() if c in _TEXT else pa.int64() if c == "attempts" else pa.float64())
            for c in COLUMNS
        ]
    )


def read(path: str | Path) -> list[dict[str, Any]]:
    """Every row written so far (none if the folder does not exist)."""
    import pyarrow.parquet as pq

    folder = Path(path)
    parts = sorted(folder.glob("part-*.parquet")) if folder.is_dir() else []
    rows: list[dict[str, Any]] = []
    for p in parts:
        rows += pq.read_table(p, schema=_schema()).to_pylist()
    return rows


def done_ids(path: str | Path) -> set[str]:
    """Item ids already written (errors included: they are recorded, not lost)."""
    return {r["item_id"] for r in read(path)}


class Writer:
    """Appends each completed task's rows as one more part file."""

    def __init__(self, path: str | Path) -> None:
        self.folder = Path(path)
        self.folder.mkdir(parents=True, exist_ok=True)
        existing = [int(p.stem.split("-")[1]) for p in self.folder.glob("part-*.parquet")]
        self._n = itertools.count(max(existing, default=-1) + 1)

    def __call__(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return
        table = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows], _schema())
        tmp = self.folder / f".part-{next(self._n):05d}.tmp"
        pq.write_table(table, tmp)
        tmp.rename(self.folder / tmp.name[1:].replace(".tmp", ".parquet"))  # atomic: whole or none
