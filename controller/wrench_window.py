"""The mean wrench over a window of F/T samples: what the contact-point and centre-of-gravity
estimates take instead of one raw sample (estimation paper, the input of eq. 1-33).

An object held still loads the sensor with a constant wrench; the sensor adds its noise to
every sample. The mean of the n samples of a window keeps the constant and divides the
standard deviation of white noise by sqrt(n), so a window of T seconds at the sensor's rate
f (n = T f samples) gains a factor sqrt(T f) over one raw sample. T = 0 is one raw sample.

The mean is taken about the window's first sample, w_0 + (1/n) sum_k (w_k - w_0): the same
value as (1/n) sum_k w_k, but exactly w_0 for a constant wrench (no rounding of n equal
terms), so averaging a noise-free hold gives the one-sample estimate bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

#: tolerance of "the window is a whole number of samples", in samples
WHOLE_TOLERANCE = 1e-6


def window_samples(window: float, rate: float, name: str = "window",
                   rate_name: str = "sensor_rate") -> int:
    """Samples in a window of T s at f Hz: n = T f, at least one (T = 0: one raw sample)."""
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not (
            math.isfinite(rate) and rate > 0):
        raise ValueError(f"{rate_name} must be a positive rate in Hz, got {rate!r}")
    if isinstance(window, bool) or not isinstance(window, int | float) or not (
            math.isfinite(window) and window >= 0):
        raise ValueError(f"{name} must be a finite time >= 0 s, got {window!r}")
    n = window * rate
    k = round(n)
    if abs(n - k) > WHOLE_TOLERANCE:
        raise ValueError(f"{name} must be a whole number of the sensor's samples "
                         f"(1/{rate:g} Hz = {1.0 / rate:g} s each): {window!r} s is "
                         f"{n:.6g} samples")
    return max(1, k)


def mean_wrench(samples) -> np.ndarray:
    """Mean of the window's samples, w = w_0 + (1/n) sum_k (w_k - w_0) (module docstring)."""
    w = np.asarray(samples, dtype=float)
    if w.ndim != 2 or w.shape[0] < 1 or not np.all(np.isfinite(w)):
        raise ValueError(f"mean_wrench: samples must be (n >= 1, m) finite values, got shape "
                         f"{w.shape}")
    return w[0] + (w - w[0]).sum(axis=0) / w.shape[0]


class WrenchWindow:
    """The last n samples of a wrench (oldest first) and their mean, for a law that is fed
    one sample per sensor period."""

    def __init__(self, n: int, size: int = 6):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"WrenchWindow: n must be a whole number >= 1, got {n!r}")
        self.n, self.size = n, size
        self._buf = np.zeros((n, size))
        self._count = 0  # samples pushed, capped at n

    def push(self, sample) -> None:
        """Add one sample, dropping the oldest once the window is full."""
        s = np.asarray(sample, dtype=float)
        if s.shape != (self.size,):
            raise ValueError(f"WrenchWindow: a sample has {self.size} values, got {s.shape}")
        self._buf[:-1] = self._buf[1:]
        self._buf[-1] = s
        self._count = min(self._count + 1, self.n)

    @property
    def full(self) -> bool:
        return self._count == self.n

    def samples(self) -> np.ndarray:
        """The samples held, oldest first (fewer than n until the window has filled)."""
        return self._buf[self.n - self._count:].copy()

    def mean(self) -> np.ndarray:
        """Mean of the samples held (``mean_wrench``); ValueError before the first sample."""
        if self._count == 0:
            raise ValueError("WrenchWindow: no sample yet")
        return mean_wrench(self._buf[self.n - self._count:])

    def state(self) -> dict:
        return {"samples": self.samples()}

    def set_state(self, state: dict) -> None:
        s = np.array(state["samples"], dtype=float).reshape(-1, self.size)
        if len(s) > self.n:
            raise ValueError(f"WrenchWindow: a state of {len(s)} samples for a window of "
                             f"{self.n}")
        self._buf[:] = 0.0
        self._count = len(s)
        if len(s):
            self._buf[self.n - len(s):] = s
