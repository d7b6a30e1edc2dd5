"""A CasADi Function evaluated straight from and into numpy arrays (``Function.buffer``): no DM
conversion of its arguments or results, which for the active set's constraint and Jacobian
evaluations costs about as much as the evaluation itself."""

from __future__ import annotations

from typing import Any

import numpy as np


class Buffered:
    """``fn`` (dense inputs and outputs) called with numpy arrays; returns its outputs as
    arrays shaped ``fn.size_out(i)``, fresh each call. One per caller and thread: the buffer
    holds the pointers of the last call."""

    def __init__(self, fn: Any) -> None:
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise TypeError(f"output {i} of {fn.name()} is not dense")
        self._buf, self._run = fn.buffer()
        self._sizes = [fn.nnz_in(i) for i in range(fn.n_in())]
        self._shapes = [fn.size_out(i) for i in range(fn.n_out())]

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        # column-major, as CasADi stores them; kept referenced until the call returns
        ins = [np.asarray(a, dtype=float).ravel(order="F").copy() for a in args]
        for i, a in enumerate(ins):
            if a.size != self._sizes[i]:
                raise TypeError(f"argument {i} has {a.size} values, not {self._sizes[i]}")
            self._buf.set_arg(i, a.data)
        outs = [np.empty(r * c) for r, c in self._shapes]
        for i, o in enumerate(outs):
            self._buf.set_res(i, o.data)
        self._run()
        return [o.reshape(shape, order="F") for o, shape in zip(outs, self._shapes, strict=True)]
