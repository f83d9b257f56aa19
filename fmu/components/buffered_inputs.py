"""Inputs written straight into a compiled step function's input buffers.

A component that calls a :class:`controller.casadi_call.BufferedFunction` every step mixes
:class:`BufferedInputs` in and calls :meth:`BufferedInputs.bind_inputs` from ``initialize``
with the buffers of its inputs: ``self.inputs[name]`` then *is* that buffer, and
``set_inputs`` copies a float64 array of the right shape into it in place (other values go
through :meth:`Component.set_inputs`, with its checks and errors, and are copied after).
Whoever replaces an entry of ``self.inputs`` instead (an FMU slave writes its scalars there)
is caught by :meth:`BufferedInputs.sync_inputs`, which ``do_step`` calls first.
"""

from __future__ import annotations

import numpy as np


class BufferedInputs:
    """Mixin for a Component whose inputs live in a step function's buffers."""

    _input_buffers: dict | None = None

    def bind_inputs(self, buffers: dict) -> None:
        """Make each ``buffers[name]`` hold the input's current value and be the input."""
        for name, buf in buffers.items():
            buf[...] = self._inputs[name]
            self._inputs[name] = buf
        self._input_buffers = buffers

    def sync_inputs(self) -> None:
        """Copy into its buffer every input that was replaced by another array."""
        inputs = self._inputs
        for name, buf in self._input_buffers.items():
            v = inputs[name]
            if v is not buf:
                buf[...] = v
                inputs[name] = buf

    def set_inputs(self, values: dict) -> None:
        bufs = self._input_buffers
        if bufs is None:  # not initialized yet
            super().set_inputs(values)
            return
        for name, v in values.items():
            buf = bufs.get(name)
            if (buf is not None and type(v) is np.ndarray and v.shape == buf.shape
                    and v.dtype == buf.dtype):
                buf[...] = v
            else:  # the general conversion and its checks
                super().set_inputs({name: v})
                buf[...] = self._inputs[name]
                self._inputs[name] = buf

    def set_state(self, state: dict) -> None:
        super().set_state(state)
        if self._input_buffers is not None:
            self.bind_inputs(self._input_buffers)
