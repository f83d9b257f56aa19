"""Execution-time models: how long a component's computation takes in simulated time.

A model gives the execution time e_j >= 0 (seconds) of the j-th job (j = 0, 1, ...) of a
component, or of a Gauss-Seidel group, from a draw stream of its own; the master turns e_j
into whole base ticks E_j = ceil(e_j / h0) and applies its rules (:mod:`fmu.system.master`).

* :class:`Constant` ``e``: e_j = e;
* :class:`Normal` ``mean, std``: e_j ~ N(mean, std^2) truncated at 0 (a negative draw is
  drawn again, so e_j has the density of N conditioned on e >= 0; mean >= 0 keeps the
  acceptance at 1/2 or more);
* :class:`Uniform` ``low, high``: e_j ~ U[low, high];
* :class:`LogNormal` ``median, sigma``: e_j = median exp(sigma z), z ~ N(0, 1);
* :class:`Trace` ``durations``: e_j = d_(j mod K), a recorded trace cycled;
* :class:`Measured` ``scale``: e_j = scale w_j, w_j the wall time of the job's own calls
  (not reproducible: the only model whose reruns differ).

Streams are seeded per unit, from the run's seed and a stable hash of the unit's name:
numpy's ``default_rng([seed, crc32(name)])``, so adding or renaming another component
changes no draw of this one, and a rerun with the same seed draws the same times.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

#: what a job still running at a later release does (the master's docstring)
OVERRUNS = ("skip", "queue", "abort")


def _time(name: str, v, positive: bool = False, what: str = "a time", unit: str = " s"
          ) -> float:
    """``v`` as a finite number >= 0 (> 0 with ``positive``), else a ValueError that
    starts with the field's name."""
    ok = (not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
          and (v > 0 if positive else v >= 0))
    if not ok:
        raise ValueError(f"{name} = {v!r}: expected {what} {'>' if positive else '>='} 0{unit}")
    return float(v)


class _Model:
    """What every model shares: ``CHECKS``, its fields' checks as arguments of
    :func:`_time` after the field's name (a field named there alone is a time >= 0 s), and
    ``TEXT``, how the summary names it (formatted with its fields)."""

    measured = False
    CHECKS: tuple = ()
    TEXT = ""

    def __post_init__(self):
        for name, *how in self.CHECKS:
            _time(name if name != "seconds" else "execution", getattr(self, name), *how)

    def describe(self) -> str:
        return self.TEXT.format(**{n: getattr(self, n) for n, *_ in self.CHECKS})


@dataclass(frozen=True)
class Constant(_Model):
    """e_j = seconds."""

    seconds: float
    CHECKS = (("seconds",),)
    TEXT = "constant {seconds:g} s"

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j = e (module docstring)."""
        return self.seconds


@dataclass(frozen=True)
class Normal(_Model):
    """e_j ~ N(mean, std^2) truncated at 0."""

    mean: float
    std: float
    CHECKS = (("mean",), ("std",))
    TEXT = "normal mean {mean:g} s, std {std:g} s, truncated at 0"

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j ~ N(mean, std^2) conditioned on e_j >= 0, by drawing again (module docstring)."""
        while True:
            e = rng.normal(self.mean, self.std)
            if e >= 0.0:
                return float(e)


@dataclass(frozen=True)
class Uniform(_Model):
    """e_j ~ U[low, high]."""

    low: float
    high: float

    def __post_init__(self):
        super().__post_init__()
        if self.high < self.low:
            raise ValueError(f"high = {self.high!r}: expected high >= low ({self.low!r})")

    CHECKS = (("low",), ("high",))
    TEXT = "uniform {low:g} to {high:g} s"

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j ~ U[low, high] (module docstring)."""
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class LogNormal(_Model):
    """e_j = median exp(sigma z), z ~ N(0, 1)."""

    median: float
    sigma: float
    CHECKS = (("median", True), ("sigma", False, "a number", ""))
    TEXT = "lognormal median {median:g} s, sigma {sigma:g}"

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j = median exp(sigma z) (module docstring)."""
        return float(self.median * math.exp(self.sigma * rng.standard_normal()))


@dataclass(frozen=True)
class Trace(_Model):
    """e_j = durations[j mod K]: a recorded trace, cycled."""

    durations: tuple
    source: str = ""

    def __post_init__(self):
        if not self.durations:
            raise ValueError("trace: no durations")
        for i, d in enumerate(self.durations):
            _time(f"trace row {i + 1}", d)

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j = d_(j mod K) (module docstring)."""
        return float(self.durations[j % len(self.durations)])

    def describe(self) -> str:
        return f"trace {self.source} ({len(self.durations)} durations, cycled)"


@dataclass(frozen=True)
class Measured(_Model):
    """e_j = scale times the job's own wall time."""

    scale: float = 1.0
    measured = True
    CHECKS = (("scale", True, "a factor", ""),)
    TEXT = "measured wall time x {scale:g} (not bit-identical on rerun)"

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j = scale w_j (module docstring)."""
        return self.scale * wall


@dataclass(frozen=True)
class Timing:
    """A unit's execution-time model, its overrun policy and the run's seed."""

    model: Constant | Normal | Uniform | LogNormal | Trace | Measured
    overrun: str = "skip"
    seed: int = 0

    def __post_init__(self):
        if self.overrun not in OVERRUNS:
            raise ValueError(f"overrun = {self.overrun!r}: expected one of "
                             f"{', '.join(OVERRUNS)}")

    def stream(self, name: str) -> np.random.Generator:
        """The unit's draws: default_rng([seed, crc32(name)]) (module docstring)."""
        return np.random.default_rng([int(self.seed), zlib.crc32(name.encode())])
