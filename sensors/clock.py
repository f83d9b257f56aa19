"""When a sensor at a fixed rate samples, for a plant that steps in whole steps."""

from __future__ import annotations

#: a sample due at k / rate is taken at a step this much earlier (the steps' round-off)
EARLY = 1e-9


def samples_due(count: int, rate: float, t: float) -> int:
    """The count of samples taken by time t: sample k is due at t >= k / rate - EARLY, and a
    step that passes several due times takes them as one sample (the count moves past all)."""
    while t >= count / rate - EARLY:
        count += 1
    return count
