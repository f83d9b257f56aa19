"""Seconds as whole numbers of base ticks: the one conversion every master, chain and
configuration check uses.

A duration T is k base steps h0 when k = round(T / h0) and |T / h0 - k| <= 1e-9 max(1, k)
(a relative tolerance: 0.1 s is 100 ticks of 1 ms although 0.1 / 0.001 is 100.00000000000001
in binary floating point); every period, latency, delay and record period of a run is
converted so, once.
"""

from __future__ import annotations

TOLERANCE = 1e-9  #: relative, on the number of ticks


def whole_ticks(seconds: float, base: float, least: int = 1) -> int | None:
    """The whole number k >= ``least`` with |T / h0 - k| <= 1e-9 max(1, |T / h0|) (module
    docstring), or None when there is none (for a caller that words its own error)."""
    n = float(seconds) / float(base)
    k = round(n)
    if abs(n - k) > TOLERANCE * max(1.0, abs(n)) or k < least:
        return None
    return int(k)


def ticks_of(seconds: float, base: float, where: str = "", least: int = 1,
             error: type[Exception] = ValueError) -> int:
    """The whole number k >= ``least`` of base steps ``base`` in ``seconds``; raises
    ``error`` naming ``where`` when there is none."""
    k = whole_ticks(seconds, base, least)
    if k is None:
        at_least = f" >= {least}" if least > 1 else ""
        raise error(f"{where + ': ' if where else ''}{float(seconds)!r} s is not a whole "
                    f"multiple{at_least} of the base step {float(base)!r} s")
    return int(k)


def nearest_tick(seconds: float, base: float) -> int:
    """The tick nearest to ``seconds`` (a time that need not fall on a tick, e.g. when a
    reference starts its transport)."""
    return int(round(float(seconds) / float(base)))


def first_tick_at(seconds: float, base: float) -> int:
    """The first tick at or after ``seconds`` (within 1e-9 of a tick counts as on it)."""
    import math

    return int(math.ceil(float(seconds) / float(base) - 1e-9))
