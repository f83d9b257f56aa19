"""Calling casadi Functions from hot loops without per-call conversion (~0.3 us a call).

casadi's ``Function.buffer()`` reads and writes raw memory in casadi's own layout: the
nonzeros of each matrix, column by column. ``dense_function`` makes every output dense so
that this layout is exactly a Fortran-ordered numpy array, which :class:`BufferedFunction`
preallocates.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def dense_function(name: str, inputs, outputs, in_names, out_names) -> ca.Function:
    """A casadi Function whose outputs are all structurally dense."""
    return ca.Function(name, inputs, [ca.densify(o) for o in outputs], in_names, out_names)


class BufferedFunction:
    """A casadi Function evaluated through preallocated Fortran-ordered numpy buffers.

    ``f(*values)`` copies the values into the input buffers, evaluates, and returns the list of
    output arrays, which are overwritten by the next call (copy what you keep). Column vectors
    are 1-D arrays, matrices 2-D (Fortran order).
    """

    def __init__(self, f: ca.Function):
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"casadi function {f.name()}: input {f.name_in(i)} is sparse")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise ValueError(f"casadi function {f.name()}: output {f.name_out(i)} is "
                                 "sparse; build it with dense_function()")
        self.f = f
        self._buf, self._trigger = f.buffer()
        self.args = [self._alloc(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
        self.res = [self._alloc(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a.reshape(-1, order="F")))
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r.reshape(-1, order="F")))

    @staticmethod
    def _alloc(rows: int, cols: int) -> np.ndarray:
        return np.zeros(rows) if cols == 1 else np.zeros((rows, cols), order="F")

    def input(self, name: str) -> np.ndarray:
        """The input buffer of the input called ``name`` (write into it in place)."""
        return self.args[self.f.index_in(name)]

    def output(self, name: str) -> np.ndarray:
        """The output buffer of the output called ``name`` (overwritten by each call)."""
        return self.res[self.f.index_out(name)]

    def evaluate(self) -> None:
        """Evaluate on the values the input buffers hold now (results into the outputs)."""
        self._trigger()

    def __call__(self, *values):
        for a, v in zip(self.args, values, strict=True):
            a[...] = v
        self._trigger()
        return self.res
