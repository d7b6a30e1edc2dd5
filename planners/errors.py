"""The core's exceptions: one root, :class:`HexaposeError`, for input the core refuses.

Expected outcomes (infeasible, limits too tight, budget spent, solver gave up) are statuses in
a result, never exceptions. An exception means the request itself is malformed, and it names
the field (``loc``), the leg or joint, and the value.
"""

from __future__ import annotations


class HexaposeError(Exception):
    """Root of every exception the core raises on purpose."""


class FieldError(HexaposeError, ValueError):
    """Malformed for this request: ``loc`` names the field (e.g. ``("limits", "jerk")``)."""

    def __init__(self, loc: tuple[str, ...], msg: str) -> None:
        super().__init__(f"{'.'.join(loc)}: {msg}")
        self.loc, self.msg = loc, msg


class SampleCapError(FieldError):
    """The requested output needs more samples than allowed (decided before sampling)."""

    def __init__(self, n_samples: int, cap: int, T: float, dt: float) -> None:
        super().__init__(
            ("options", "dt"),
            f"a plan of T = {T:.4g} s at dt = {dt:g} s has {n_samples} samples, over the cap "
            f"of {cap}; use a larger dt, or output 'none' for the report alone",
        )
        self.n_samples, self.cap, self.T, self.dt = n_samples, cap, T, dt


class UnknownNameError(HexaposeError, KeyError):
    """A name (back-end, preset, check) that is not registered; ``loc`` names the field."""

    def __init__(self, loc: tuple[str, ...], msg: str) -> None:
        super().__init__(msg)
        self.loc, self.msg = loc, msg

    def __str__(self) -> str:  # KeyError would quote the message
        return self.msg
