"""The jobs of one timed unit (a component with an execution-time model, or the
Gauss-Seidel group with one): which releases start a job, with which inputs, when it
finishes, whether it is abandoned, and the counts and per-job log of a run.

The rules are (R), (Q), (F), (A) and (P) of :mod:`fmu.system.master`'s docstring; the
master calls :meth:`Jobs.release` for each member due at a release tick, before its step,
and :meth:`Jobs.done` after it, and publishes what ``done`` hands back.
"""

from __future__ import annotations

import math
import os
import sys
from collections import Counter
from dataclasses import dataclass

from ..component import Component
from .execution import Timing
from .ticks import first_tick_at

#: the most jobs of a unit the per-job log keeps (the counts cover every job)
LOG_MAX = 100_000


@dataclass(frozen=True)
class WorkerClock:
    """The model of a unit computed in a worker process (rule (W) of the master): its job's
    execution time is the wall time from release to the tick the reply is found, E = m - s."""

    measured = True

    def draw(self, rng, j: int, wall: float) -> float:
        """e_j = the job's wall time in the worker (rule (W))."""
        return wall

    def describe(self) -> str:
        return "worker (measured)"


def can_restore(component: Component) -> bool:
    """Whether ``component`` can save and restore its state (fmu.component: a component
    whose law has a memory says so by overriding ``law_state`` or ``get_state``)."""
    kind = type(component)
    return (kind.law_state is not Component.law_state
            or kind.get_state is not Component.get_state)


class Jobs:
    """One unit's jobs (module docstring). ``members``: (slot, a) in stepping order, a the
    ticks after which a member's outputs would be shown without a model (0 for a
    Gauss-Seidel member seen at once); ``kept``: per member, the inputs a waiting job keeps
    from its release (those not fed by another member of the unit)."""

    def __init__(self, name: str, timing: Timing, period: int, h0: float, members: list,
                 kept: dict):
        self.name, self.timing, self.period, self.h0 = name, timing, period, h0
        self.model, self.policy = timing.model, timing.overrun
        self.group = len(members) > 1
        self.remote = isinstance(self.model, WorkerClock)  # rule (W): computed in a worker
        self.running = False  # a worker's job released and not yet arrived
        self._rng = timing.stream(name)
        self._slots = [s for s, _ in members]
        self._shown = max(a for _, a in members)
        self._first, self._last = members[0][0].name, members[-1][0].name
        self._kept = kept
        self._busy = 0  # tick at which the running job finishes (<= n: none runs at n)
        self._started = -1  # start tick of the current job
        self._release = -1
        self._waiting = None  # (release tick, {member: kept inputs}) of the waiting job
        self._stored = None  # the kept inputs of the current job, when it waited
        self._ticks = 0  # E of the current job
        self._seconds = 0.0
        self._wall = 0.0
        self._saved = None  # (states, (last outputs, last step tick)) when it may abort
        self._outs: list = []
        self.jobs = self.overruns = self.skipped = self.aborted = 0
        self.latency = Counter()  # ticks from release to visible -> jobs
        self.log = {k: [] for k in ("release", "start", "finish", "visible", "execution_s",
                                    "outcome")}

    def release(self, name: str, n: int, inputs: dict) -> dict | None:
        """Rules (R) and (Q): the inputs member ``name`` steps with at its release tick n, or
        None when it does not step at n (skipped, or its sample kept for a waiting job)."""
        waiting = self._waiting
        if name != self._first:
            if waiting is not None and waiting[0] == n:  # (Q): keep this member's sample
                waiting[1][name] = {k: inputs[k] for k in self._kept[name]}
                return None
            if self._started != n:
                return None
            if self._stored is not None:
                inputs.update(self._stored[name])
            return inputs
        if n < self._busy:  # a job runs: (R) skip, or (Q) wait if none waits yet
            if self.policy == "queue" and waiting is None:
                self._waiting = (n, {name: {k: inputs[k] for k in self._kept[name]}})
            else:
                self.skipped += 1
            return None
        release, self._stored = n, None
        if waiting is not None:  # (Q): the waiting job starts in place of this release
            release, self._stored = waiting
            self._waiting = None
            self.skipped += 1
            inputs.update(self._stored[name])
        self._start(n, release)
        return inputs

    def _start(self, n: int, release: int) -> None:
        """Rule (F) at a job's start: its execution time (unless measured afterwards) and,
        when it may be abandoned (A), every member's state."""
        self._started, self._release = n, release
        self._wall, self._outs = 0.0, []
        if not self.model.measured:
            self._execution(self.model.draw(self._rng, self.jobs, 0.0))
        if self.remote:  # (W): busy until the reply is found
            self._busy, self.running = sys.maxsize, True
        self._saved = None
        if self.policy == "abort" and (self.model.measured or self._ticks > self.period):
            self._saved = ([s.component.get_state() for s in self._slots],
                           [(s.last_outputs, s.last_step_tick) for s in self._slots])
        self.jobs += 1

    def _execution(self, seconds: float) -> None:
        """E = ceil(e / h0) base ticks (rule (F))."""
        self._seconds = seconds
        self._ticks = first_tick_at(seconds, self.h0)

    def done(self, entry, n: int, outs: dict, wall: float):
        """After member ``entry``'s step at n: None while members of the job remain, else
        (E, [(entry, outputs), ...]) to publish by rule (P), the list empty when the job is
        abandoned (A) (its members' states then restored)."""
        self._wall += wall
        self._outs.append((entry, outs))
        if entry.name != self._last:
            return None
        if self.model.measured:
            self._execution(self.model.draw(None, self.jobs - 1, self._wall))
        E = self._ticks
        overran = E > self.period
        self.overruns += overran
        if self.policy == "abort" and overran:
            self._abandon()
            self._note(n, None, "aborted")
            return E, []
        self._busy = n + E
        self._note(n, n + max(self._shown, E), "done")
        return E, self._outs

    def arrived(self, m: int, published: list, wall: float):
        """Rule (W): the reply of the running job found at tick m: E = m - s, the job's
        wall time in the worker; (E, [(entry, outputs), ...]) to publish by rule (P)."""
        s = self._started
        self._seconds, self._ticks = wall, m - s
        self.running = False
        self.overruns += self._ticks > self.period
        self._busy = m
        self._note(s, s + max(self._shown, self._ticks), "done")
        return self._ticks, published

    def _abandon(self) -> None:
        """Rule (A): the job's outputs never appear and its members are as before it."""
        states, last = self._saved
        for s, state, (outs, tick) in zip(self._slots, states, last, strict=True):
            s.component.set_state(state)
            s.last_outputs, s.last_step_tick = outs, tick
        self.aborted += 1

    def _note(self, n: int, visible: int | None, outcome: str) -> None:
        """One job into the counts and the per-job log."""
        if visible is not None:
            self.latency[visible - self._release] += 1
        log = self.log
        if len(log["start"]) < LOG_MAX:
            for k, v in (("release", self._release), ("start", n),
                         ("finish", n + self._ticks), ("visible", visible),
                         ("execution_s", self._seconds), ("outcome", outcome)):
                log[k].append(v)

    def figures(self) -> dict:
        """The summary's figures: model, policy, jobs, overruns, skipped releases (aborted
        jobs under abort) and the latency (visible - release) p50, p99 and max in ms."""
        out = {"model": self.model.describe(), "overrun": self.policy, "jobs": self.jobs,
               "overruns": self.overruns, "skipped": self.skipped,
               "bit_identical": not self.model.measured,
               "latency_ms": {q: round(_rank(self.latency, f) * self.h0 * 1e3, 9)
                              if self.latency else None
                              for q, f in (("p50", 0.5), ("p99", 0.99), ("max", 1.0))}}
        if self.policy == "abort":
            out["aborted"] = self.aborted
        if self.remote:  # (W): the job still running at the end never appeared
            out.update(unfinished=int(self.running), cores=os.cpu_count())
        return out


def _rank(counts: Counter, q: float) -> int:
    """The nearest-rank q-quantile of the counted values: the smallest v with at least
    ceil(q N) of the N values at or below it."""
    need = max(1, math.ceil(q * sum(counts.values()) - 1e-9))
    seen = 0
    for v in sorted(counts):
        seen += counts[v]
        if seen >= need:
            return v
    return max(counts)
