"""The two forms of the hot loops (docs/architecture.md, "Compiled kernels"): ``"compiled"``
(numba, the default) and ``"numpy"``; one check of the name for every function that takes it."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import FieldError

ENGINES = ("compiled", "numpy")


def compiled(engine: str) -> bool:
    """True for ``"compiled"``, False for ``"numpy"``; any other name is a :class:`FieldError`
    on ``engine``."""
    if engine not in ENGINES:
        raise FieldError(("engine",), f"must be one of {ENGINES}, not {engine!r}")
    return engine == "compiled"


def kernel_arrays(*arrays: Any, dtype: Any = float) -> list[np.ndarray]:
    """Each array as a writable C-contiguous ``dtype`` array (a copy only where needed), as the
    compiled kernels take them: numba compiles one signature per layout, read-only flag
    included."""
    want = np.dtype(dtype)
    return [
        a
        if type(a) is np.ndarray
        and a.dtype == want
        and a.flags.c_contiguous
        and a.flags.writeable
        and a.flags.aligned
        else np.require(a, want, ("C", "W", "A"))
        for a in arrays
    ]
