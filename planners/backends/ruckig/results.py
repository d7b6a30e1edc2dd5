"""Ruckig's answers as statuses: its result codes in words, and a failed calculation as
``infeasible``, ``limits_too_tight`` or ``solver_failed`` with the reason."""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from ...planning import BackendOutput, Status

# Ruckig's result codes (its C++ enum; the Python binding lacks some of them)
RESULT_WORDS = {
    -1: "an error Ruckig does not name",
    -100: "the input is invalid",
    -101: "the trajectory would be longer than Ruckig's numerical range",
    -102: "a position limit is violated",
    -104: "a limit is zero",
    -110: "no time-optimal profile was found for a coordinate (step 1)",
    -111: "the coordinates could not be synchronised (step 2)",
}


def calculate(
    ruckig: Any, otg: Any, inp: Any, traj: Any, info: dict[str, Any]
) -> BackendOutput | None:
    """Ruckig's calculation into ``traj``; None when it worked, else a status in words (Ruckig's
    own text, which dumps its whole input, goes to ``details.ruckig_error``)."""
    try:
        result = otg.calculate(inp, traj)
    except ruckig.RuckigError as e:  # Ruckig raises on a failed step, with its input dumped
        text = str(e)
        code = -111 if "step 2" in text else -110 if "step 1" in text else -100
        return failed(code, inp, {**info, "ruckig_error": text})
    except ValueError as e:  # a result code missing from the Python enum, e.g. -101
        found = re.search(r"-\d+", str(e))
        return failed(int(found.group()) if found else -1, inp, info)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        return failed(int(result.value), inp, info)
    return None


def failed(code: int, inp: Any, info: dict[str, Any]) -> BackendOutput:
    """A Ruckig failure as a status: the start beyond the posture limits is ``infeasible``
    (say so: no profile starts from there), a duration past Ruckig's range or a zero limit is
    ``limits_too_tight``, the rest ``solver_failed``; the code is in ``details``."""
    info = {**info, "ruckig_result": code}
    words = RESULT_WORDS.get(code, f"Ruckig's result {code}")
    v0, a0 = np.abs(inp.current_velocity), np.abs(inp.current_acceleration)
    vmax, amax = np.asarray(inp.max_velocity), np.asarray(inp.max_acceleration)
    over = [i for i in range(len(v0)) if v0[i] > vmax[i] or a0[i] > amax[i]]
    if over:
        i = over[0]
        why = (
            f"ruckig: {words}: the start moves faster than the joint limits allow in posture "
            f"coordinate {i} (|ẋ| = {v0[i]:.4g}, limit {vmax[i]:.4g}; |ẍ| = {a0[i]:.4g}, "
            f"limit {amax[i]:.4g}); slow the body down first, or plan with the quintic"
        )
        return BackendOutput(Status.INFEASIBLE, None, why, info)
    if code in (-101, -104):
        return BackendOutput(Status.LIMITS_TOO_TIGHT, None, f"ruckig: {words}", info)
    return BackendOutput(Status.SOLVER_FAILED, None, f"ruckig: {words}", info)
