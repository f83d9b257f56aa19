"""A six-axis force/torque sensor: the true wrench sampled at a rate and held, plus a constant
bias and white noise, with dropouts."""

from __future__ import annotations

import numpy as np

from .clock import samples_due


class ForceTorqueSensor:
    """One wrist sensor: ``due(t)``, then ``take(wrench, rng)`` when it is, then ``output(t)``
    at every step.

    ``bias`` (6) is added to every sample; ``force_noise`` and ``torque_noise`` are the
    standard deviations of the force and the moment channels. ``dropouts``: faults of this
    sensor; while one is active (the first active in the list), the output is the one given
    before the dropout began (``value`` ``"hold"``) or zeros (``"zero"``). A dropout changes
    no draw: samples are taken, and their noise drawn, as without it.
    """

    __slots__ = ("rate", "_bias", "_noisy", "_scale", "_dropouts", "_count", "_sample",
                 "_held", "_last")

    def __init__(self, rate: float, bias=(0.0,) * 6, force_noise: float = 0.0,
                 torque_noise: float = 0.0, dropouts=()):
        self.rate = rate
        self._bias = np.asarray(bias, float).tolist()
        self._noisy = force_noise > 0 or torque_noise > 0
        self._scale = np.repeat([force_noise, torque_noise], 3).tolist()
        self._dropouts = tuple(dropouts)
        self.reset()

    def reset(self) -> None:
        """No sample taken yet, no dropout seen."""
        self._count = 0
        self._sample = None  # the last sample (held between samples)
        self._held = None  # the output held through the current dropout
        self._last = None  # the last output (tracked only with dropouts)

    def due(self, t: float) -> bool:
        """Whether a sample is due at t (then it counts as taken: call :meth:`take`)."""
        n = samples_due(self._count, self.rate, t)
        if n == self._count:
            return False
        self._count = n
        return True

    def take(self, wrench: list, rng: np.random.Generator) -> None:
        """Sample the true wrench (6 floats, force then moment): w + b + s z with z ~ N(0, I)
        of six draws from ``rng`` (none without noise)."""
        if self._noisy:
            z = rng.normal(0.0, 1.0, 6).tolist()
            w = [x + b + e * k for x, b, e, k in zip(wrench, self._bias, z, self._scale,
                                                     strict=True)]
        else:
            w = [x + b for x, b in zip(wrench, self._bias, strict=True)]
        self._sample = np.array(w)

    def output(self, t: float) -> np.ndarray:
        """What the sensor gives at t: the last sample, or through a dropout the held output
        or zeros. A held sample, or a held output, is the same array while held."""
        if not self._dropouts:
            return self._sample
        fault = next((f for f in self._dropouts if f.active(t)), None)
        if fault is None:
            self._held = None
            out = self._sample
        elif fault.value == "zero":
            out = np.zeros(6)
        else:
            if self._held is None:  # what the reader had before the dropout
                self._held = (self._sample if self._last is None else self._last).copy()
            out = self._held
        self._last = out
        return out

    def state(self) -> dict:
        """Everything the next outputs depend on (the arrays themselves: copy to keep)."""
        return {"count": self._count, "sample": self._sample, "held": self._held,
                "last": self._last}

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` (of a sensor with the same parameters)."""
        self._count, self._sample = state["count"], state["sample"]
        self._held, self._last = state["held"], state["last"]
