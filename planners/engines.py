"""The two forms of the hot loops (docs/architecture.md, "Compiled kernels"): ``"compiled"``
(numba, the default) and ``"numpy"``; one check of the name for every function that takes it."""

from __future__ import annotations

from .errors import FieldError

ENGINES = ("compiled", "numpy")


def compiled(engine: str) -> bool:
    """True for ``"compiled"``, False for ``"numpy"``; any other name is a :class:`FieldError`
    on ``engine``."""
    if engine not in ENGINES:
        raise FieldError(("engine",), f"must be one of {ENGINES}, not {engine!r}")
    return engine == "compiled"
