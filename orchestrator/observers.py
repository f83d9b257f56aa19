"""The observers a ``duet run`` gives the master (:meth:`fmu.system.master.Master.run`):
recording, QP events, progress, pacing to the wall clock, signals and the stop after a
drop. The judge is one too (:mod:`orchestrator.judge`). Each only reads the master."""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

from fmu.system.observer import Observer
from fmu.system.step_times import StepTimes
from fmu.system.ticks import nearest_tick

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


@dataclass(frozen=True)
class RealTime:
    """How ``duet run --realtime`` paces: ``factor`` X simulated seconds per wall-clock
    second (2: twice as fast as real time, 0.5: half as fast), and the last ``spin_us``
    microseconds before each deadline spent reading the clock instead of sleeping."""

    factor: float = 1.0
    spin_us: float = 0.0


class Pacing(Observer):
    """Soft real time to absolute deadlines: tick k starts no earlier than
    d_k = t_0 + k h0 / X on the wall clock (t_0: the clock when the run's first tick was
    due, X: the factor), so a late tick shifts no later deadline (no drift).

    The wait sleeps until d_k - s (s: the spin window), then reads the clock until it shows
    d_k or later; it ends at the first reading r_k >= d_k, and the tick's lateness is
    L_k = r_k - d_k, never negative, recorded for every tick that completes (an early tick
    shows the sleep's overshoot or the spin's last reading, a late one how late it was).
    ``clock`` and ``sleep`` are injectable (a test drives them); the statistics
    (:meth:`report`) are kept in bounded memory: :class:`fmu.system.step_times.StepTimes`
    histograms (quantiles to within 1.2 %, exact maximum and counts) and the last second's
    tick ends for the rolling real-time factor."""

    def __init__(self, ticks: int, pace: RealTime = RealTime(), clock=time.perf_counter,
                 sleep=time.sleep):
        self.ticks, self.pace, self.clock, self.sleep = ticks, pace, clock, sleep
        self.spin = pace.spin_us * 1e-6
        self.lateness = self.behind = None  # StepTimes of every tick's L_k / of the ticks
        # already past d_k when their wait began; made when h0 is known
        self.pending = None  # (L_k, behind) of the tick under way

    def initialized(self, master) -> None:
        self.h = master.h0
        self.lateness = StepTimes(budget=self.h / self.pace.factor)  # late: L_k > h0 / X
        self.behind = StepTimes()
        self.window = max(1, nearest_tick(1.0, self.h))  # ticks in 1 s of simulated time
        self.t0 = self.clock()
        self.ends = deque([self.t0], maxlen=self.window + 1)  # wall time tick k ended
        self._start(master.tick, self.t0)

    def tick_done(self, master) -> None:
        now = self.clock()
        lateness, behind = self.pending
        self.lateness.add(lateness)
        if behind:
            self.behind.add(lateness)
        self.ends.append(now)
        if master.tick < self.ticks:  # (after the last tick there is none to start)
            self._start(master.tick, now)

    def _start(self, k: int, now: float) -> None:
        """Wait for d_k = t_0 + k h0 / X: sleep to d_k - s, read the clock from there on."""
        deadline = self.t0 + k * self.h / self.pace.factor
        behind = now > deadline
        while now < deadline:
            if deadline - now > self.spin:
                self.sleep(deadline - now - self.spin)
            now = self.clock()
        self.pending = (now - deadline, behind)

    def report(self) -> dict:
        """summary.json's ``realtime`` (its keys explained in run_notes.REALTIME)."""
        n = self.lateness.count if self.lateness is not None else 0
        lat = _p50_p99_max_us(self.lateness) if n else (None, None, None)
        behind = self.behind.count if n else 0
        jitter = _p50_p99_max_us(self.behind) if behind else (0.0, 0.0, 0.0)
        return {"late_ticks": self.lateness.misses if n else 0, "ticks": n,
                **dict(zip(("jitter_us_median", "jitter_us_p99", "jitter_us_max"), jitter,
                           strict=True)),
                "lateness_us": dict(zip(("p50", "p99", "max"), lat, strict=True)),
                "behind_ticks": behind, **self._factors(n), "factor": self.pace.factor,
                "spin_us": self.pace.spin_us}

    def _factors(self, n: int) -> dict:
        """rtf_total = n h0 / (e_n-1 - t_0) and rtf_rolling = w h0 / (e_n-1 - e_n-1-w) over
        the last w = min(n, 1 s / h0) ticks (e_k: the wall time tick k ended)."""
        if not n or self.ends[-1] <= self.t0:
            return {"rtf_total": None, "rtf_rolling": None, "rtf_window_s": None}
        w = len(self.ends) - 1
        span = self.ends[-1] - self.ends[0]
        return {"rtf_total": n * self.h / (self.ends[-1] - self.t0),
                "rtf_rolling": w * self.h / span if span > 0 else None,
                "rtf_window_s": w * self.h}



def _p50_p99_max_us(times: StepTimes) -> tuple:
    """The median, 99th percentile and maximum of ``times``, in microseconds."""
    return times.quantile(0.5) * 1e6, times.quantile(0.99) * 1e6, times.max * 1e6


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
