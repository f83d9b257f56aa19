"""The observers a ``duet run`` gives the master (:meth:`fmu.system.master.Master.run`):
recording, QP events, progress, pacing to the wall clock, signals and the stop after a
drop. The judge is one too (:mod:`orchestrator.judge`). Each only reads the master."""

from __future__ import annotations

import time

import numpy as np

from fmu.system.observer import Observer

from .plan import RunPlan
from .progress import Progress
from .recorder import Recorder
from .signals import Interrupted


class Recording(Observer):
    """The recorded signals at tick 0 and every ``every`` ticks (:mod:`orchestrator.recorder`)."""

    def __init__(self, recorder: Recorder, every: int):
        self.recorder, self.every = recorder, every

    def initialized(self, master) -> None:
        self.recorder.add(0.0, master)

    def tick_done(self, master) -> None:
        n = master.tick
        if n % self.every == 0:
            self.recorder.add(master.time_of(n), master)

    def finished(self, master) -> None:
        self.recorder.close()


def recorded_signals(plan: RunPlan, master) -> list:
    """(component, Variable) of each recorded signal: the plan's, else every output."""
    names = plan.record_signals or [(n, v.name) for n, s in master.slots.items()
                                    for v in s.component.of("output")]
    return [(c, master.slots[c].component.variable(s)) for c, s in names]


class QPEvents(Observer):
    """The times at which a QP saturated or was left unsolved, from the components that
    report either (read after their own steps only)."""

    def __init__(self, master):
        self.saturated: list[float] = []
        self.unsolved: list[tuple[str, float]] = []
        self.slots = [(n, s) for n, s in master.slots.items()
                      if {v.name for v in s.component.of("output")} & {"saturated",
                                                                       "unsolved"}]

    def tick_done(self, master) -> None:
        n = master.tick
        for name, slot in self.slots:
            if slot.last_step_tick == n - 1:
                outs = slot.last_outputs
                t_step = round((n - 1) * master.h0, 9)
                if "saturated" in outs and outs["saturated"][0] > 0:
                    self.saturated.append(t_step)
                if "unsolved" in outs and outs["unsolved"][0] > 0:
                    self.unsolved.append((name, t_step))


class ProgressBar(Observer):
    """A progress bar on stderr with the simulated time and the real-time factor."""

    EVERY = 200  # ticks

    def __init__(self, ticks: int):
        self.bar = Progress(ticks, "duet run", "tick")

    def initialized(self, master) -> None:
        self.t_wall = time.perf_counter()

    def tick_done(self, master) -> None:
        n = master.tick
        if n % self.EVERY == 0:
            wall = time.perf_counter() - self.t_wall
            self.bar.postfix(t=f"{n * master.h0:.2f}s", rtf=f"{n * master.h0 / wall:.2f}")
            self.bar.update(self.EVERY)

    def finished(self, master) -> None:
        self.bar.close()


class Pacing(Observer):
    """Soft real time: each tick starts no earlier than its simulated time on the wall
    clock; a tick that starts late adds its lateness (the jitter)."""

    def __init__(self, ticks: int):
        self.ticks = ticks
        self.lateness: list[float] = []

    def initialized(self, master) -> None:
        self.t_wall = time.perf_counter()
        self._wait(master)

    def tick_done(self, master) -> None:
        if master.tick < self.ticks:  # (after the last tick there is none to start)
            self._wait(master)

    def _wait(self, master) -> None:
        ahead = master.tick * master.h0 - (time.perf_counter() - self.t_wall)
        if ahead > 0:
            time.sleep(ahead)
        else:
            self.lateness.append(-ahead)

    def report(self) -> dict:
        lat = np.asarray(self.lateness) * 1e6
        return {"late_ticks": int(lat.size), "ticks": self.ticks,
                "jitter_us_median": float(np.median(lat)) if lat.size else 0.0,
                "jitter_us_p99": float(np.percentile(lat, 99)) if lat.size else 0.0,
                "jitter_us_max": float(lat.max()) if lat.size else 0.0}


class Signals(Observer):
    """Ends the run with :class:`Interrupted` after the tick in which a signal was noted
    (``noted``: the list :func:`orchestrator.signals.noting` fills), or before the first
    tick when one came while the components were being built."""

    def __init__(self, noted: list[int]):
        self.noted = noted

    def initialized(self, master) -> None:
        self.tick_done(master)

    def tick_done(self, master) -> None:
        if self.noted:
            raise Interrupted(self.noted[0])


class StopAfterDrop(Observer):
    """Ends the run ``after`` seconds after the judge saw the box drop (the rest is the box
    falling)."""

    def __init__(self, judge, after: float):
        self.judge, self.after = judge, after
        self.stopped = False

    def tick_done(self, master) -> bool:
        dropped = self.judge.dropped_at
        if dropped is not None and master.tick * master.h0 >= dropped + self.after - 1e-12:
            self.stopped = True
        return self.stopped
