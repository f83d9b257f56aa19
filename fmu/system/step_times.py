"""Step times in bounded memory: a log-binned histogram plus a thinned series.

A run of N steps of a component keeps, whatever N:

* exact count, sum, minimum, maximum, and the count of steps over a budget (deadline
  misses, compared as each step is added);
* a histogram with ``BINS_PER_DECADE`` logarithmic bins from 10 ns to 100 s, from which
  quantiles (median, p99) are read to within one bin, a relative 10^(1/200) - 1 = 1.2 %;
* a series of at most ``SERIES_MAX`` samples evenly spaced over the run (every k-th step;
  when the series fills up, every other sample is dropped and k doubles), for plots of the
  step time over the run.

Memory is fixed at construction: :class:`StepTimes` holds a 2000-bin histogram and a series
of 8192 floats (and a buffer of at most 2048 steps not yet folded in), about 100 kB, for a
run of any length.
"""

from __future__ import annotations

import math

import numpy as np

BINS_PER_DECADE = 200
LOW, HIGH = 1e-8, 1e2  # s; values outside land in the first / last bin
SERIES_MAX = 8192

_DECADES = round(math.log10(HIGH / LOW))
_NBINS = _DECADES * BINS_PER_DECADE
_SCALE = BINS_PER_DECADE / math.log(10.0)
_LOG_LOW = math.log(LOW)


class StepTimes:
    """Step times of one component (module docstring). ``add`` appends to a short buffer
    (about 0.15 us); every ``BATCH`` steps, and before any figure is read, the
    buffer is folded into the histogram, the counters and the series with numpy."""

    BATCH = 2048

    def __init__(self, budget: float = math.inf):
        self.budget = float(budget)
        self._hist = np.zeros(_NBINS, dtype=np.int64)
        self._n = 0
        self._total = 0.0
        self._min = math.inf
        self._max = 0.0
        self._misses = 0
        self._series = np.zeros(SERIES_MAX)
        self._kept = 0
        self._every = 1
        self._buf: list[float] = []

    def add(self, dt: float) -> None:
        """Record one step of ``dt`` seconds."""
        buf = self._buf
        buf.append(dt)
        if len(buf) >= self.BATCH:
            self._fold()

    def sink(self):
        """A callable that records one step of ``dt`` seconds more cheaply than ``add``: it
        only buffers, so whoever calls it calls :meth:`flush` at least every ``BATCH``
        steps (the master does every 1024 ticks) to keep the memory bounded."""
        return self._buf.append

    def flush(self) -> None:
        """Fold the buffered steps into the figures now (reading a figure does it too)."""
        self._fold()

    def _fold(self) -> None:
        """Fold the buffered steps into the figures (as one by one; the total is summed a
        block at a time, so it may differ from a one-by-one sum in its last bits)."""
        if not self._buf:
            return
        a = np.asarray(self._buf, dtype=float)
        self._buf.clear()
        i = ((np.log(np.maximum(a, LOW)) - _LOG_LOW) * _SCALE).astype(np.int64)
        self._hist += np.bincount(np.clip(i, 0, _NBINS - 1), minlength=_NBINS)
        self._keep(a)
        self._n += a.size
        self._total += float(a.sum())
        self._min = min(self._min, float(a.min()))
        self._max = max(self._max, float(a.max()))
        self._misses += int(np.count_nonzero(a > self.budget))

    def _keep(self, a: np.ndarray) -> None:
        """Every k-th step of ``a`` (global step numbers) into the series, halving it (and
        doubling k) whenever a due step finds it full."""
        pos = 0
        while pos < a.size:
            pos += (-(self._n + pos)) % self._every  # the next due step
            take = a[pos::self._every]
            room = SERIES_MAX - self._kept
            if take.size <= room:
                self._series[self._kept:self._kept + take.size] = take
                self._kept += take.size
                return
            self._series[self._kept:] = take[:room]
            pos += room * self._every
            self._series[: SERIES_MAX // 2] = self._series[::2]
            self._kept = SERIES_MAX // 2
            self._every *= 2

    @property
    def count(self) -> int:
        return self._n + len(self._buf)

    def __len__(self) -> int:
        return self.count

    @property
    def total(self) -> float:
        self._fold()
        return self._total

    @property
    def min(self) -> float:
        self._fold()
        return self._min

    @property
    def max(self) -> float:
        self._fold()
        return self._max

    @property
    def misses(self) -> int:
        """Steps longer than the budget."""
        self._fold()
        return self._misses

    @property
    def series(self) -> np.ndarray:
        """Every k-th step time (s), k as small as keeps at most SERIES_MAX of them."""
        self._fold()
        return self._series[: self._kept].copy()

    @property
    def every(self) -> int:
        """k: the series holds steps 0, k, 2k, ..."""
        self._fold()
        return self._every

    def quantile(self, q: float) -> float | None:
        """The q-quantile (0..1) to within one bin (the bin's geometric centre, clamped to
        the exact minimum and maximum); None before the first step."""
        self._fold()
        if self._n == 0:
            return None
        if q <= 0.0 or q >= 1.0:
            return self._min if q <= 0.0 else self._max
        rank = q * (self._n - 1)
        i = int(np.searchsorted(np.cumsum(self._hist), rank, side="right"))
        centre = math.exp(_LOG_LOW + (i + 0.5) / _SCALE)
        return min(max(centre, self._min), self._max)

    def stats_us(self) -> dict:
        """Median, mean, p99 and max in microseconds (None before the first step)."""
        if self.count == 0:
            return {"step_us_median": None, "step_us_mean": None, "step_us_p99": None,
                    "step_us_max": None}
        return {"step_us_median": self.quantile(0.5) * 1e6,
                "step_us_mean": self.total / self.count * 1e6,
                "step_us_p99": self.quantile(0.99) * 1e6, "step_us_max": self.max * 1e6}
