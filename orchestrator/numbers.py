"""The one check of a number a user gives (a configuration field, a sweep field): a finite
int or float, not a boolean (TOML's ``true`` is not 1), within the bounds the code can
represent and the field allows.

Times are bounded on both sides: the master counts whole nanoseconds
(:data:`MIN_STEP_S`), and no time may exceed :data:`MAX_TIME_S` (the plant's bound on its
events' times, about 11.6 days), so a tick count, an alarm or a period converted to ticks
never overflows.
"""

from __future__ import annotations

import math

from plant_dart.events import MAX_TIME

MIN_STEP_S = 1e-9  #: the smallest time step: the master's clock counts nanoseconds
MAX_TIME_S = float(MAX_TIME)  #: the largest time anywhere in a run or a sweep
MAX_SEED = 2**32 - 1  #: seeds are what a sweep draws for its points: 32-bit, >= 0


def _show(x) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _bounds(lo, hi, lo_open, hi_open) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"in {left}{'-inf' if lo is None else _show(lo)}, " \
           f"{'inf' if hi is None else _show(hi)}{right}"


def number(where: str, v, lo: float | None = None, hi: float | None = None, *,
           lo_open: bool = False, hi_open: bool = False, integer: bool = False,
           what: str = "a number", error: type[Exception] = ValueError):
    """``v`` as a float (an int with ``integer``) when it is a finite number within
    [lo, hi] (an open end with ``lo_open`` / ``hi_open``); else ``error`` naming ``where``,
    what was expected and what was given."""
    kind = "an integer" if integer else what
    ok = (not isinstance(v, bool) and isinstance(v, int if integer else int | float)
          and math.isfinite(v))
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        span = ("(finite)" if lo is None and hi is None
                else _bounds(lo, hi, lo_open, hi_open))
        raise error(f"{where}: expected {kind} {span}, got {v!r}")
    return int(v) if integer else float(v)


def positive_time(where: str, v, error: type[Exception] = ValueError) -> float:
    """A time step or a duration: MIN_STEP_S <= v <= MAX_TIME_S seconds."""
    return number(where, v, MIN_STEP_S, MAX_TIME_S, what="a positive time in seconds",
                  error=error)


def nonnegative_time(where: str, v, error: type[Exception] = ValueError) -> float:
    """A start, a delay or a latency: 0 <= v <= MAX_TIME_S seconds."""
    return number(where, v, 0.0, MAX_TIME_S, what="a time >= 0 s", error=error)


def seed(where: str, v, error: type[Exception] = ValueError) -> int:
    return number(where, v, 0, MAX_SEED, integer=True, error=error)
