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
of 8192 floats, about 80 kB, for a run of any length.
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
    """Step times of one component (module docstring); ``add`` costs about half a
    microsecond."""

    def __init__(self, budget: float = math.inf):
        self.budget = float(budget)
        self._counts = [0] * _NBINS  # Python ints are cheaper to bump than numpy's
        self.count = 0
        self.total = 0.0
        self.min = math.inf
        self.max = 0.0
        self.misses = 0
        self._series = np.zeros(SERIES_MAX)
        self._kept = 0
        self._every = 1

    def add(self, dt: float) -> None:
        """Record one step of ``dt`` seconds."""
        i = int((math.log(dt) - _LOG_LOW) * _SCALE) if dt > LOW else 0
        self._counts[i if i < _NBINS else _NBINS - 1] += 1
        if self.count % self._every == 0:
            if self._kept == SERIES_MAX:  # full: keep every other sample, take half as many
                self._series[: SERIES_MAX // 2] = self._series[::2]
                self._kept = SERIES_MAX // 2
                self._every *= 2
            if self.count % self._every == 0:
                self._series[self._kept] = dt
                self._kept += 1
        self.count += 1
        self.total += dt
        if dt > self.max:
            self.max = dt
        if dt < self.min:
            self.min = dt
        if dt > self.budget:
            self.misses += 1

    def __len__(self) -> int:
        return self.count

    @property
    def series(self) -> np.ndarray:
        """Every k-th step time (s), k as small as keeps at most SERIES_MAX of them."""
        return self._series[: self._kept].copy()

    @property
    def every(self) -> int:
        """k: the series holds steps 0, k, 2k, ..."""
        return self._every

    def quantile(self, q: float) -> float | None:
        """The q-quantile (0..1) to within one bin (the bin's geometric centre, clamped to
        the exact minimum and maximum); None before the first step."""
        if self.count == 0:
            return None
        if q <= 0.0 or q >= 1.0:
            return self.min if q <= 0.0 else self.max
        counts = np.asarray(self._counts)
        rank = q * (self.count - 1)
        i = int(np.searchsorted(np.cumsum(counts), rank, side="right"))
        centre = math.exp(_LOG_LOW + (i + 0.5) / _SCALE)
        return min(max(centre, self.min), self.max)

    def stats_us(self) -> dict:
        """Median, mean, p99 and max in microseconds (None before the first step)."""
        if self.count == 0:
            return {"step_us_median": None, "step_us_mean": None, "step_us_p99": None,
                    "step_us_max": None}
        return {"step_us_median": self.quantile(0.5) * 1e6,
                "step_us_mean": self.total / self.count * 1e6,
                "step_us_p99": self.quantile(0.99) * 1e6, "step_us_max": self.max * 1e6}
