"""Disturbance scenarios as data: a list of timed events applied to the box.

An event is a mapping with a ``type``:

* ``force``: ``direction`` (3, box frame unless ``frame = "world"``), ``magnitude`` (N),
  ``start`` and ``duration`` (s), optional ``ramp`` (s) for a linear rise and fall;
* ``mass``: ``mass`` (kg) added to the box at ``start`` (s), optional ``offset`` (3, m, in
  the box frame) of the added mass's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ForceEvent:
    direction: np.ndarray
    magnitude: float
    start: float
    duration: float
    ramp: float = 0.0
    frame: str = "box"

    def force(self, t: float) -> np.ndarray:
        """The force vector at time t (zero outside the event)."""
        if t < self.start or t >= self.start + self.duration:
            return np.zeros(3)
        s = 1.0
        if self.ramp > 0:
            s = min(1.0, (t - self.start) / self.ramp, (self.start + self.duration - t) / self.ramp)
        return s * self.magnitude * self.direction


@dataclass(frozen=True)
class MassEvent:
    mass: float
    start: float
    offset: np.ndarray


def _time(ev: dict, key: str, i: int, required: bool = True) -> float:
    if key not in ev:
        if required:
            raise ValueError(f"plant event {i}: missing {key!r}")
        return 0.0
    v = ev[key]
    if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise ValueError(f"plant event {i}: {key} must be a finite time >= 0, got {v!r}")
    return float(v)


def parse_events(events: list) -> tuple[list[ForceEvent], list[MassEvent]]:
    """Check and convert the event list; every error names the event and its field."""
    forces, masses = [], []
    for i, ev in enumerate(events or []):
        if not isinstance(ev, dict) or "type" not in ev:
            raise ValueError(f"plant event {i}: must be a table with a 'type'")
        kind = ev["type"]
        allowed = {"force": {"type", "direction", "magnitude", "start", "duration", "ramp",
                             "frame"},
                   "mass": {"type", "mass", "start", "offset"}}
        if kind not in allowed:
            raise ValueError(f"plant event {i}: type must be 'force' or 'mass', got {kind!r}")
        extra = sorted(set(ev) - allowed[kind])
        if extra:
            raise ValueError(f"plant event {i}: unknown field(s) {', '.join(extra)}")
        start = _time(ev, "start", i)
        if kind == "force":
            d = np.asarray(ev.get("direction", ()), float)
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
                raise ValueError(f"plant event {i}: direction must be 3 finite numbers, not all 0")
            mag = ev.get("magnitude")
            if not isinstance(mag, int | float) or not math.isfinite(mag):
                raise ValueError(f"plant event {i}: magnitude must be a finite number")
            frame = ev.get("frame", "box")
            if frame not in ("box", "world"):
                raise ValueError(f"plant event {i}: frame must be 'box' or 'world'")
            forces.append(ForceEvent(d / np.linalg.norm(d), float(mag), start,
                                     _time(ev, "duration", i), _time(ev, "ramp", i, False),
                                     frame))
        else:
            m = ev.get("mass")
            if not isinstance(m, int | float) or not math.isfinite(m) or m <= 0:
                raise ValueError(f"plant event {i}: mass must be a positive number, got {m!r}")
            off = np.asarray(ev.get("offset", (0.0, 0.0, 0.0)), float)
            if off.shape != (3,) or not np.all(np.isfinite(off)):
                raise ValueError(f"plant event {i}: offset must be 3 finite numbers")
            masses.append(MassEvent(float(m), start, off))
    masses.sort(key=lambda e: e.start)
    return forces, masses
