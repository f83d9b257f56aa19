"""Disturbance scenarios as data: a list of timed events applied to the box.

An event is a mapping with a ``type``:

* ``force``: ``direction`` (3, box frame unless ``frame = "world"``), ``magnitude`` (N),
  ``start`` and ``duration`` (s), optional ``ramp`` (s) for a linear rise and fall;
* ``mass``: ``mass`` (kg) added to the box at ``start`` (s) as a point mass, optional
  ``offset`` (3, m, in the box frame) of its centre. A negative ``mass`` removes that much
  of the mass earlier events added, most recent first (a weight taken out of the box): each
  removed part leaves from the offset it was added at, and a weight removed in part keeps
  the rest of its mass there (a removal takes no ``offset``). Events with the same
  ``start`` apply in the order listed. Removing more than has been added by then is an
  error naming the event, raised when the events are read, before anything runs;
* ``ft_dropout``: a wrist sensor fails from ``start`` for ``duration`` (s): ``side`` is
  ``left``, ``right`` or ``both``; ``value`` ``hold`` (it keeps returning its last reading,
  the default) or ``zero`` (it returns zeros);
* ``camera_loss``: no new box pose from the camera from ``start`` for ``duration`` (s): the
  controller keeps the last frame it had.

(``component_fault`` events are the master's, orchestrator.config.)

Physical bounds (a value outside them is an error, not a result): a force up to
``MAX_FORCE`` = 1 kN in magnitude, an added or removed mass up to ``MAX_MASS`` = 100 kg
(not 0), an offset up
to 1 m, times up to ``MAX_TIME`` = 1e6 s. Numbers are numbers: true/false are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_FORCE = 1e3  # N
MAX_MASS = 100.0  # kg
MAX_OFFSET = 1.0  # m
MAX_TIME = 1e6  # s


def _number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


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
class SensorFault:
    """An ``ft_dropout`` (sides, value) or a ``camera_loss`` over [start, start + duration)."""

    kind: str
    start: float
    duration: float
    sides: tuple = ()
    value: str = "hold"

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass(frozen=True)
class MassEvent:
    """A mass change at ``start``: ``mass`` > 0 adds a point mass at ``offset`` (box frame);
    ``mass`` < 0 removes the point masses ``parts`` ((kg taken, offset), most recent first).
    ``total`` is the mass added by all events so far, this one included."""

    mass: float
    start: float
    offset: np.ndarray
    parts: tuple = ()
    total: float = 0.0

    def points(self) -> tuple:
        """The signed point masses this event adds to the box: ((kg, offset), ...)."""
        if self.mass > 0:
            return ((self.mass, self.offset),)
        return tuple((-m, off) for m, off in self.parts)


MASS_TOL = 1e-9  # kg: a removal may exceed what is present by this much (round-off)


def _resolve_removals(masses: list[tuple[int, MassEvent]]) -> list[MassEvent]:
    """The events in time order (the listed order at equal starts) with each removal's
    parts taken from the most recent remaining masses, and the running total; a removal of
    more than is present is an error naming it."""
    stack = []  # [kg remaining, offset] of the added masses, oldest first
    out, total = [], 0.0  # (the running sum, as the plant kept it before removals existed)
    for i, ev in sorted(masses, key=lambda ie: ie[1].start):
        if ev.mass > 0:
            stack.append([ev.mass, ev.offset])
            total += ev.mass
            out.append(MassEvent(ev.mass, ev.start, ev.offset, total=total))
            continue
        need = -ev.mass
        present = math.fsum(m for m, _ in stack)
        if need > present + MASS_TOL:
            raise ValueError(f"plant event {i} (mass {ev.mass:g} kg at {ev.start:g} s): "
                             f"removes {need:g} kg but only {present:g} kg has been added by "
                             f"then")
        parts = []
        while need > 1e-12 and stack:
            top = stack[-1]
            take = min(need, top[0])
            parts.append((take, top[1]))
            need -= take
            top[0] -= take
            if top[0] <= 1e-12:
                stack.pop()
        total = total + ev.mass if stack else 0.0
        out.append(MassEvent(ev.mass, ev.start, np.zeros(3), tuple(parts), total))
    return out


def _time(ev: dict, key: str, i: int, required: bool = True) -> float:
    if key not in ev:
        if required:
            raise ValueError(f"plant event {i}: missing {key!r}")
        return 0.0
    v = ev[key]
    if not _number(v) or not 0 <= v <= MAX_TIME:
        raise ValueError(f"plant event {i}: {key} must be a time in [0, {MAX_TIME:g}] s, "
                         f"got {v!r}")
    return float(v)


def parse_events(events: list) -> tuple[list[ForceEvent], list[MassEvent]]:
    """Check and convert the event list; every error names the event and its field. The
    disturbances are returned; the sensor faults come from :func:`parse_faults`."""
    return _parse(events)[:2]


def parse_faults(events: list) -> list[SensorFault]:
    """The ``ft_dropout`` and ``camera_loss`` events (checked as :func:`parse_events` does)."""
    return _parse(events)[2]


def _parse(events: list):
    if events is None:
        events = []
    if not isinstance(events, list | tuple):
        raise ValueError(f"plant events must be a list of event tables, got {events!r}")
    forces, masses, faults = [], [], []
    for i, ev in enumerate(events):
        if not isinstance(ev, dict) or "type" not in ev:
            raise ValueError(f"plant event {i}: must be a table with a 'type'")
        kind = ev["type"]
        allowed = {"force": {"type", "direction", "magnitude", "start", "duration", "ramp",
                             "frame"},
                   "mass": {"type", "mass", "start", "offset"},
                   "ft_dropout": {"type", "side", "start", "duration", "value"},
                   "camera_loss": {"type", "start", "duration"}}
        if kind not in allowed:
            raise ValueError(f"plant event {i}: type must be one of {', '.join(allowed)}, "
                             f"got {kind!r}")
        extra = sorted(set(ev) - allowed[kind])
        if extra:
            raise ValueError(f"plant event {i}: unknown field(s) {', '.join(extra)}")
        start = _time(ev, "start", i)
        if kind in ("ft_dropout", "camera_loss"):
            sides = ()
            if kind == "ft_dropout":
                side = ev.get("side", "both")
                if side not in ("left", "right", "both"):
                    raise ValueError(f"plant event {i}: side must be 'left', 'right' or "
                                     f"'both', got {side!r}")
                sides = {"left": ("l",), "right": ("r",), "both": ("l", "r")}[side]
                if ev.get("value", "hold") not in ("hold", "zero"):
                    raise ValueError(f"plant event {i}: value must be 'hold' or 'zero', got "
                                     f"{ev.get('value')!r}")
            duration = _time(ev, "duration", i)
            if kind == "camera_loss" and start == 0 and duration > 0:
                raise ValueError(f"plant event {i}: a camera_loss from t = 0 loses the "
                                 "camera's first frame, and the controller would have no box "
                                 "pose at all; start it after the first frame")
            faults.append(SensorFault(kind, start, duration, sides, ev.get("value", "hold")))
        elif kind == "force":
            d = ev.get("direction", ())
            if not (isinstance(d, list | tuple) and len(d) == 3 and all(map(_number, d))) \
                    or not any(d):
                raise ValueError(f"plant event {i}: direction must be 3 finite numbers, not all "
                                 f"0, got {d!r}")
            d = np.asarray(d, float)
            mag = ev.get("magnitude")
            if not _number(mag) or abs(mag) > MAX_FORCE:
                raise ValueError(f"plant event {i}: magnitude must be a number of newtons up to "
                                 f"{MAX_FORCE:g} N, got {mag!r}")
            frame = ev.get("frame", "box")
            if frame not in ("box", "world"):
                raise ValueError(f"plant event {i}: frame must be 'box' or 'world'")
            forces.append(ForceEvent(d / np.linalg.norm(d), float(mag), start,
                                     _time(ev, "duration", i), _time(ev, "ramp", i, False),
                                     frame))
        else:
            m = ev.get("mass")
            if not _number(m) or m == 0 or abs(m) > MAX_MASS:
                raise ValueError(f"plant event {i}: mass must be a non-zero number of kg up to "
                                 f"{MAX_MASS:g} kg in magnitude (< 0 removes), got {m!r}")
            if m < 0 and "offset" in ev:
                raise ValueError(f"plant event {i}: a removal (mass < 0) takes no offset: the "
                                 f"removed mass leaves from where it was added")
            off = ev.get("offset", (0.0, 0.0, 0.0))
            if not (isinstance(off, list | tuple) and len(off) == 3 and all(map(_number, off))) \
                    or max(abs(x) for x in off) > MAX_OFFSET:
                raise ValueError(f"plant event {i}: offset must be 3 numbers within "
                                 f"{MAX_OFFSET:g} m, got {off!r}")
            off = np.asarray(off, float)
            masses.append((i, MassEvent(float(m), start, off)))
    return forces, _resolve_removals(masses), faults
