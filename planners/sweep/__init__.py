"""Batch plans and design sweeps (docs/sweeps.md): a :class:`SweepSpec` of robots (presets or
files, with parameter ranges), stances, goals and back-ends, run in batches in this process or on
a dask.distributed cluster, its rows written to a Parquet dataset that an interrupted sweep
resumes from.

``run(spec, client=None)`` returns the rows; with ``client`` (a ``distributed.Client``) the
batches run on its workers, retried on failure and, if still failing, recorded with their error.
dask and pyarrow are imported only when a cluster or a file is used (the ``sweep`` extra).
"""

from .engine import (
    COLUMNS,
    Batch,
    Item,
    batches,
    count,
    items,
    run,
    run_batch,
    run_batches,
    variants,
)
from .spec import GoalSpec, Range, RobotSpec, SweepSpec

__all__ = [
    "COLUMNS",
    "Batch",
    "GoalSpec",
    "Item",
    "Range",
    "RobotSpec",
    "SweepSpec",
    "batches",
    "count",
    "items",
    "run",
    "run_batch",
    "run_batches",
    "variants",
]
