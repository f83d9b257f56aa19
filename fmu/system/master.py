"""The multi-rate master: steps components at their own periods on an integer tick clock.

Time. The base step is h0 seconds; time is the integer tick n, t = n h0 (10 000 ticks of
1 ms end at exactly 10.0 s because n is counted, never t accumulated). As in libcosim, time
is kept in integer nanoseconds and turned into seconds only for the component: t_n =
(n h0_ns) / 1e9 and a step of p ticks from t_n is h = t_(n+p) - t_n, so t + h is exactly
the next time point and a component sees the same doubles under both masters. Component c has the
period P_c = p_c h0 with p_c a whole number of ticks; it steps at the ticks n = 0, p_c,
2 p_c, ... < N, i.e. N/p_c times over a run of N ticks. Rates that do not divide each other
(e.g. 3 and 7 ticks) are exact for the same reason: each component's ticks are multiples
of its own integer period.

Value transfer, default (Jacobi, as libcosim's fixed-step algorithm). Let y_c(n) be the
value of output y of component c *visible* at tick n, and u the input it feeds through a
connection with delay d ticks. At each tick n, every component due at n reads

    u(n) = y(n - d)                         (y(m) = y_init for m < 0)

(a delayed connection, d >= 1, reads the value visible at the start of tick n - d, before
any Gauss-Seidel member of that tick had stepped), then all due components step over
[t_n, t_n + P_c]; c's new outputs become visible at n + p_c and are held (zero-order hold)
until its next update:

    y_c(m) = y_c,k    for n_k + p_c <= m < n_{k+1} + p_c,   y_c(m) = y_c,init before n_0 + p_c

where n_k is c's k-th step tick and y_c,k its outputs after that step. So a 1 ms plant's
outputs after the step [t, t + 1 ms] are read at t + 1 ms, and a 100 ms controller's
command computed from the state at t is applied over [t + 100 ms, t + 200 ms].

Options (per component):
* ``visible="next_tick"``: outputs visible at n + 1 instead of n + p_c (zero-latency
  visibility of a slow controller's output from the next base tick);
* ``latency`` (whole ticks L >= 1): visible at n + L instead, whatever the period (a fixed
  computational latency: the output of the step that started at t is applied from
  t + latency on, e.g. an MPC that runs on another computer; L may exceed the period, and
  then several results are in flight); it takes precedence over ``visible``;
* Gauss-Seidel (``order=[...]``): components due at the same tick step one after the other
  in that order, and each one's outputs are visible at once (at n) to those after it; the
  others keep the Jacobi rule and see them from the next tick, or, for a component with a
  ``latency`` L, from n + L (a pipeline computed together and applied L later, as the
  paper's MPC + QP on another computer).

Execution time (per component: ``Slot.timing``; or for the Gauss-Seidel group:
``order_timing``; either is a *unit* of period p with releases at the ticks n of rule (D)).
Job j of a unit has the execution time e_j >= 0 s of its model (:mod:`.execution`), E_j =
ceil(e_j / h0) base ticks (a time within 1e-9 of a tick is on it). Let b be the tick at which
the unit's last job finishes (b = 0 before the first):

    (R) at a release n >= b a job starts, s = n; at a release n < b (a job runs):
        skip:  the release is dropped: the unit does not step at n and its zero-order
               hold keeps the outputs last made visible;
        queue: its job waits, keeping the inputs sampled at n, if no job waits yet;
               else it is dropped as under skip;
    (Q) a waiting job, released at r, starts at the first release s >= b, in place of the
        release at s (whose own sample is dropped, counted as skipped), with u(r): the
        inputs sampled at r (for the group, those from outside it; the members' outputs
        to each other are computed at s). So a queued step comes a whole number of
        periods after the last one, with data older by s - r;
    (F) a job started at s reads its inputs at s ((Q): at r), its members step in the
        order at s as one computation, each once: do_step(t_s, t_(s+p) - t_s), and it
        finishes at f = s + E_j;
    (P) its outputs become visible at
            v = max(V(s), s + E_j) = s + max(a, E_j)
        with a of rule (V) of :mod:`.schedule` (a = 0 for a Gauss-Seidel member without
        a latency, seen at once), and are held until the next job's v (the rules above
        never make a later job's v earlier; at one tick the later job's outputs are
        published last); connection delays apply on top, u(n) = y(n - d). E_j = 0 is
        the rule without a model. With E_j >= 1 the group's members hand their outputs
        to the members after them at once (they compute in one job) and everyone sees
        them at v; a Gauss-Seidel member with a model of its own hands them to no one
        before v (its computation has not finished);
    (A) abort: every release starts a job; a job with f > s + p, still running at its
        next release, is abandoned there: its outputs never appear, and its members'
        states are restored to those before it (get_state / set_state; a component that
        cannot restore its state is refused).

    (W) a unit computed in a worker (``Slot.worker``: its own process, as on another
        computer; the Gauss-Seidel group shares one) has the model
        :class:`~fmu.system.jobs.WorkerClock`: at a release s that starts a job (R, Q) the
        master sends the members' inputs and goes on without waiting; at each tick m,
        before publishing, it looks for the reply, and the one found at m gives
        E_j = m - s (the job's real time, read on the tick grid), so (P) makes its outputs
        visible at max(V(s), m), and the unit's members show them as stepped at m
        (``last_step_tick``). The unit is busy (R) until m. A job still running when the
        run ends never appears (counted as ``unfinished``); abort is refused (the worker
        cannot give up a running computation); a worker that dies fails the run at the
        job's release time.

A job with E_j > p is an overrun; its latency is v - r (r = s but under (Q)). Why one
period per job, even after skipped releases: a job is one execution of the component's
code, as on the target computer, whose law runs once per activation with its configured
period (the MPC solves once, an observer integrates one period, the measured wall time is
one job's); stepping the skipped time as well (h = s - s_prev) would make a law with its
own period compute h / P times with held inputs, a catch-up the target never does. The
component's time then jumps over skipped releases: FMI does not require contiguous
communication points (the Reference FMUs decided not to check them, modelica/Reference-FMUs
#461), and no Duet component or FMU checks them; a law that integrates over time falls
behind by the skipped periods, as the real task would.

Who is due at a tick and from which tick a step's outputs are seen are rules (D) and (V) of
:mod:`fmu.system.schedule`, tabled once per run; the Python chain FMU steps its members with
this master (:mod:`fmu.components.chain`) and the native chain is composed by the same rules
(:mod:`fmu.native.chain`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..component import Component
from . import schedule
from .execution import Timing
from .jobs import Jobs, WorkerClock, can_restore
from .schedule import GS_LATE, GS_NOW
from .step_times import StepTimes
from .worker import Worker, WorkerDied

_clock = time.perf_counter
_MAX_CYCLE = schedule.MAX_CYCLE  # ticks: the longest cycle of due slots tabled
_FOLD_EVERY = 1024  # ticks between folds of the buffered step times
_TIMED = 3  # a slot of a timed unit, published by rule (P) (beside schedule's kinds)


class ComponentError(RuntimeError):
    """A component failed; the message names it, the phase and the simulation time."""

    def __init__(self, name: str, phase: str, t: float, exc: BaseException):
        what = str(exc) or type(exc).__name__
        at = "" if phase == "initialize" else f" at t = {t:.6g} s"
        super().__init__(f"component {name!r} failed in {phase}{at}: {what}")
        self.component, self.phase, self.time = name, phase, t


@dataclass
class Connection:
    """``source.output`` feeds ``target.input`` with a delay of ``delay`` ticks."""

    source: str
    output: str
    target: str
    input: str
    delay: int = 0


@dataclass(slots=True)
class Slot:
    """A component as the master runs it: its integer period and visibility options."""

    name: str
    component: Component
    period: int  # ticks
    visible: str = "period"  # "period" or "next_tick"
    latency: int = 0  # ticks
    calls: int = 0
    #: wall time of each full call (set inputs + step + get outputs), bounded in memory;
    #: the master makes it with the period as the budget
    step_times: StepTimes | None = None
    #: outputs of the latest step, whenever they become visible (for judging a run)
    last_outputs: dict = field(default_factory=dict)
    last_step_tick: int = -1
    #: its execution-time model and overrun policy (module docstring), None: none
    timing: Timing | None = None
    #: computed in a worker process (rule (W)), made there again by ``build`` (picklable)
    worker: bool = False
    build: object = None

    def delay_of_outputs(self) -> int:
        """Rule (V) of :mod:`fmu.system.schedule`: ticks from a step to its outputs shown."""
        return schedule.shown_after(self.period, self.visible, self.latency)


class _Due:
    """One slot as the tick loop steps it, resolved once: the slot, its component and
    period, its undelayed connections as (input, source, output) and its delayed ones as
    (input, source, output, delay), the ticks until its outputs are shown (rule (V) of
    :mod:`fmu.system.schedule`), how they are published, its step-time sink and the inputs
    mapping it is handed; for a slot of a timed unit, its jobs, how it would be published
    without them (``base``) and after how many ticks (``shown``, a of rule (P))."""

    __slots__ = ("slot", "name", "component", "period", "plain", "delayed", "after", "kind",
                 "add_time", "inputs", "job", "base", "shown", "remote")

    def __init__(self, slot: Slot, connections: list[Connection], kind: int):
        self.slot, self.name, self.component = slot, slot.name, slot.component
        self.period = slot.period
        self.plain = [(c.input, c.source, c.output) for c in connections if not c.delay]
        self.delayed = [(c.input, c.source, c.output, c.delay) for c in connections if c.delay]
        self.after = slot.delay_of_outputs()
        self.kind = self.base = kind
        self.shown = 0 if kind == GS_NOW else self.after
        self.add_time = slot.step_times.sink()
        self.inputs: dict = {}
        self.job: Jobs | None = None
        self.remote: _Remote | None = None


class _Remote:
    """A unit computed in a worker (rule (W)): the worker, the unit's jobs, its members'
    records in order, the sample being gathered at a release and that release's tick."""

    __slots__ = ("worker", "job", "entries", "sample", "started", "last")

    def __init__(self, worker: Worker, job: Jobs, entries: list):
        self.worker, self.job, self.entries = worker, job, entries
        self.sample: dict = {}
        self.started = -1
        self.last = entries[-1].name


class Master:
    """Steps the slots tick by tick; see the module docstring for the semantics.

    Outputs are passed on as the components return them, never copied: a component's
    ``get_outputs`` gives arrays it does not change afterwards (a new step makes new ones),
    and a component does not change the arrays it is given as inputs. ``strict=True`` makes
    every published array read-only, so a component that breaks either rule fails loudly
    (the tests run the stacks so).
    """

    def __init__(self, base_step: float, slots: list[Slot], connections: list[Connection],
                 order: list[str] | None = None, time_steps: bool = True,
                 strict: bool = False, order_timing: Timing | None = None,
                 make_worker=Worker):
        if not base_step > 0:
            raise ValueError(f"base step must be positive, got {base_step}")
        self.h0 = float(base_step)
        self._h0_ns = round(self.h0 * 1e9)
        if self._h0_ns < 1 or abs(self._h0_ns - self.h0 * 1e9) > 1e-6 * self._h0_ns:
            raise ValueError(f"base step must be a whole number of nanoseconds, got {base_step}")
        self.slots = {s.name: s for s in slots}
        self.connections = connections
        self.order = list(order) if order else None
        self.time_steps = time_steps
        self.strict = strict
        self.order_timing = order_timing
        self.make_worker = make_worker  # makes a unit's worker (rule (W)); a test scripts one
        for s in slots:
            if int(s.period) != s.period or s.period < 1:
                raise ValueError(f"component {s.name}: period must be a whole number >= 1 of "
                                 f"base steps, got {s.period}")
            if s.visible not in ("period", "next_tick"):
                raise ValueError(f"component {s.name}: visible must be 'period' or 'next_tick'")
            if int(s.latency) != s.latency or s.latency < 0:
                raise ValueError(f"component {s.name}: latency must be a whole number >= 0 of "
                                 f"base steps, got {s.latency}")
            s.step_times = StepTimes(s.period * self.h0)
        for c in connections:
            self._check(c)
        self._check_timing()
        self._inputs_of = {n: [c for c in connections if c.target == n] for n in self.slots}
        gs = set(self.order or ())
        # the stepping order: the Jacobi slots in declaration order, then the GS ones in theirs
        self._stepping = ([(s, False) for s in slots if s.name not in gs]
                          + [(self.slots[n], True) for n in self.order or ()])
        max_delay = max([c.delay for c in connections] + [0])
        self._history_len = max_delay + 1
        self.tick = 0
        self.faults: dict[str, tuple[int, str]] = {}  # scenario-injected component faults
        self.jobs: dict[str, Jobs] = {}  # the timed units' jobs, made at initialize
        self._remotes: list[_Remote] = []  # the units computed in workers (rule (W))

    def _check(self, c: Connection) -> None:
        """A connection joins an output and an input of one size (checked once, so that the
        steps pass values on unchecked)."""
        where = f"connection {c.source}.{c.output} -> {c.target}.{c.input}"
        for name in (c.source, c.target):
            if name not in self.slots:
                raise ValueError(f"{where}: no component {name!r}")
        try:
            out = self.slots[c.source].component.variable(c.output)
            inp = self.slots[c.target].component.variable(c.input)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if out.causality != "output" or inp.causality != "input":
            raise ValueError(f"{where}: must go from an output to an input")
        if out.size != inp.size:
            raise ValueError(f"{where}: sizes differ ({out.size} and {inp.size})")
        if c.delay < 0:
            raise ValueError(f"{where}: delay must be >= 0 ticks, got {c.delay}")

    def _units(self) -> list[tuple[str, Timing, list[Slot]]]:
        """The timed units: each slot with a model of its own (named as it), then the
        Gauss-Seidel group with ``order_timing`` (named by its members joined with '+')."""
        gs = set(self.order or ())
        group = [self.slots[n] for n in self.order or ()]
        remote = bool(group) and any(m.worker for m in group)
        units = [(s.name, _worker_timing(s.timing) if s.worker else s.timing, [s])
                 for s in self.slots.values()
                 if (s.timing is not None or s.worker) and not (remote and s.name in gs)]
        if remote:
            units.append(("+".join(self.order), _worker_timing(self.order_timing), group))
        elif self.order_timing is not None and self.order:
            units.append(("+".join(self.order), self.order_timing, group))
        return units

    def _check_timing(self) -> None:
        """What rules (R) to (A) need: a Timing per unit, the group's members of one period
        and without a model of their own, a clock for a measured model, components that can
        restore their state for abort."""
        if self.order_timing is not None and not self.order:
            raise ValueError("order_timing: a model for the Gauss-Seidel group needs an order")
        group = self.order_timing if any(self.slots[n].worker for n in self.order or ()) \
            else None
        for name, timing in [(s.name, s.timing) for s in self.slots.values() if s.worker] + [
                ("order_timing", group)]:
            if timing is not None and not _real(timing.model):
                raise ValueError(f"{name}: in a worker the execution time is the real one; a "
                                 "model other than \"measured\" (scale 1) is refused")
        for name, timing, members in self._units():
            if not isinstance(timing, Timing):
                raise ValueError(f"{name}: timing must be an fmu.system.execution.Timing, got "
                                 f"{type(timing).__name__}")
            if len({m.period for m in members}) > 1:
                raise ValueError(f"order_timing: the members of the order ({name}) must share "
                                 f"one period, got {[m.period for m in members]} ticks")
            if isinstance(timing.model, WorkerClock):
                self._check_worker(name, timing, members)
                continue
            own = [m.name for m in members if len(members) > 1 and m.timing is not None]
            if own:
                raise ValueError(f"order_timing: {', '.join(own)} has a model of its own; the "
                                 "group's model is the one of its members")
            if timing.model.measured and not self.time_steps:
                raise ValueError(f"{name}: a measured execution time needs time_steps=True")
            for m in members if timing.overrun == "abort" else ():
                if not can_restore(m.component):
                    raise ValueError(f"component {m.name}: overrun = 'abort' restores an "
                                     "abandoned job's state (get_state / set_state), which "
                                     f"{type(m.component).__name__} cannot")

    def _check_worker(self, name: str, timing: Timing, members: list[Slot]) -> None:
        """What rule (W) needs: every member of the unit in the worker, each with a way to
        be built there and no model of its own, a policy that is not abort."""
        for m in members:
            if not m.worker:
                raise ValueError(f"{name}: a Gauss-Seidel group runs in one worker, all of "
                                 f"its members or none ({m.name} is not in it)")
            if m.build is None:
                raise ValueError(f"component {m.name}: a worker builds it again, which needs "
                                 "Slot.build")
            if len(members) > 1 and m.timing is not None:
                raise ValueError(f"component {m.name}: in the group's worker, its time is "
                                 "the group's; it takes no model of its own")
        if timing.overrun == "abort":
            raise ValueError(f"{name}: overrun = 'abort' is refused in a worker (the worker "
                             "cannot give up a running computation); use skip or queue")

    def _make_jobs(self, every: list[_Due]) -> dict[str, Jobs]:
        """One :class:`Jobs` per timed unit, its members' records marked as timed (their
        inputs kept by a waiting job: all of a component's, the group's from outside it)."""
        by_name = {e.name: e for e in every}
        jobs = {}
        for name, timing, members in self._units():
            inside = {m.name for m in members} if len(members) > 1 else set()
            kept = {m.name: tuple(c.input for c in self._inputs_of[m.name]
                                  if c.source not in inside) for m in members}
            job = Jobs(name, timing, members[0].period, self.h0,
                       [(m, by_name[m.name].shown) for m in members], kept)
            for m in members:
                by_name[m.name].job, by_name[m.name].kind = job, _TIMED
            jobs[name] = job
            if job.remote:
                entries = [by_name[m.name] for m in members]
                links = [(c.source, c.output, c.target, c.input) for m in members
                         for c in self._inputs_of[m.name] if c.source in inside]
                worker = self.make_worker(name, [(m.name, m.build) for m in members], links)
                self._remotes.append(_Remote(worker, job, entries))
                for e in entries:
                    e.remote = self._remotes[-1]
        return jobs

    def _table_due_slots(self) -> None:
        """The tick loop's work, resolved once at initialize: each slot as a :class:`_Due`
        record of what its full call needs, in stepping order, and the table of those due at
        each tick of the cycle (:func:`fmu.system.schedule.due_table`), so a tick touches no
        slot that is not due and tests no period. A cycle longer than ``_MAX_CYCLE`` ticks
        (periods with a huge common multiple) is not tabled; the slots due are then found
        each tick (:func:`fmu.system.schedule.due_at`). The step times' sinks are taken
        here: a slot's ``step_times`` replaced after initialize is not filled."""
        every = [_Due(s, self._inputs_of[s.name], schedule.publishing(gs, s.latency))
                 for s, gs in self._stepping]
        self.jobs = self._make_jobs(every)
        self._periods = [e.period for e in every]
        table = schedule.due_table(self._periods, _MAX_CYCLE)
        self._every = every
        if table is None:
            self._cycle = 0
        else:
            self._cycle = len(table)
            self._due = [[every[i] for i in row] for row in table]

    def initialize(self) -> None:
        """Initialize every component and make its initial outputs visible from tick 0."""
        self._visible: dict[str, dict] = {}
        for s in self.slots.values():
            try:
                s.component.initialize()
                outs = s.component.get_outputs()
            except Exception as exc:
                raise ComponentError(s.name, "initialize", 0.0, exc) from exc
            self._visible[s.name] = self._published(s, {k: np.array(v, float)
                                                        for k, v in outs.items()})
        # History of visible values for delayed connections: tick -> {comp: outputs}
        # (the outputs themselves are never changed, so the mapping is enough).
        self._history: dict[int, dict] = {}
        self._initial = dict(self._visible)
        self._schedule: dict[int, list] = {}  # visible tick -> [(slot name, outputs)]
        self._next: list = []  # (slot name, outputs) visible at the next tick
        self._table_due_slots()
        for r in self._remotes:
            try:
                r.worker.start()
            except WorkerDied as exc:
                raise ComponentError(r.worker.names[0], "initialize", 0.0, exc) from exc
        self.tick = 0

    def _published(self, s: Slot, outs: dict) -> dict:
        """``outs`` as passed on; under ``strict`` each checked (a float array of the
        declared size) and made read-only."""
        if self.strict:
            for k, v in outs.items():
                size = s.component.variable(k).size
                if not (isinstance(v, np.ndarray) and v.dtype == np.float64
                        and v.shape == (size,)):
                    raise ValueError(f"component {s.name}: output {k!r} must be a float array "
                                     f"of shape ({size},), got {type(v).__name__} "
                                     f"{getattr(v, 'shape', '')}")
                v.flags.writeable = False
        return outs

    def _value(self, src: str, out: str, delay: int, n: int):
        """u(n) = y(n - d), y_init before tick 0 (module docstring)."""
        if delay == 0:
            return self._visible[src][out]
        m = n - delay
        if m < 0:
            return self._initial[src][out]
        return self._history[m][src][out]

    def _publish_due(self) -> None:
        """Make visible what becomes visible at the current tick: the results due then,
        and the last tick's 1-tick results (the step of this tick publishes nothing more)."""
        vis = self._visible
        due = self._schedule.pop(self.tick, None)
        if due:
            for name, outs in due:
                vis[name] = outs
        nxt = self._next
        if nxt:
            for name, outs in nxt:
                vis[name] = outs
            nxt.clear()

    def step_tick(self) -> None:
        """Advance one base tick: publish due outputs, step the due components.

        One loop for every option (timing, strict, faults: each a flag tested per call), so
        the path the tests take is the path a run takes."""
        n = self.tick
        vis = self._visible
        nxt = self._next
        pending = self._schedule
        if self._remotes:
            self._poll(n)
        if nxt or pending:
            self._publish_due()
        if self._history_len > 1:
            self._history[n] = dict(vis)
            self._history.pop(n - self._history_len, None)
        if self._cycle:
            due = self._due[n % self._cycle]
        else:
            due = [self._every[i] for i in schedule.due_at(self._periods, n)]
        ns = self._h0_ns
        t = (n * ns) / 1e9
        h1 = ((n + 1) * ns) / 1e9 - t  # = time_of(n + 1) - time_of(n)
        clock = _clock if self.time_steps else None
        strict_or_faults = self.strict or self.faults
        special = strict_or_faults or self.jobs
        # Jacobi (first): every due component reads the values visible at n; their new
        # outputs become visible at n + delay >= n + 1, so reading in turn is reading before
        # any writes. Gauss-Seidel (after, in the configured order): each sees the ones
        # before it at once (those with a latency through ``fresh``, the others through the
        # visible values, which no Jacobi slot reads again this tick); the Jacobi slots see
        # a GS slot's outputs from the next tick, or after its latency.
        try:
            fresh = None
            for e in due:
                inputs = e.inputs
                if fresh is None:
                    for i, src, o in e.plain:
                        inputs[i] = vis[src][o]
                else:
                    for i, src, o in e.plain:
                        inputs[i] = (fresh[src] if src in fresh else vis[src])[o]
                if e.delayed:
                    for i, src, o, d in e.delayed:
                        inputs[i] = self._value(src, o, d, n)
                p = e.period
                h = h1 if p == 1 else ((n + p) * ns) / 1e9 - t
                s = e.slot
                if special:
                    if e.job is not None:  # rules (R), (Q): does it step, with what
                        inputs = e.job.release(e.name, n, inputs)
                        if inputs is None:
                            continue
                    self._check_fault(s, n, t)
                    if e.remote is not None:  # (W): sent to its worker, not stepped here
                        self._send(e, n, t, h, inputs)
                        continue
                comp = e.component
                try:
                    if clock is not None:
                        t0 = clock()
                        comp.take_inputs(inputs)
                        comp.do_step(t, h)
                        outs = comp.get_outputs()
                        dt = clock() - t0
                        e.add_time(dt)
                    else:
                        comp.take_inputs(inputs)
                        comp.do_step(t, h)
                        outs = comp.get_outputs()
                        dt = 0.0
                    if strict_or_faults:
                        self._published(s, outs)
                except Exception as exc:
                    raise ComponentError(e.name, "step", t, exc) from exc
                s.calls += 1
                s.last_outputs = outs
                s.last_step_tick = n
                kind = e.kind
                if kind:
                    if kind == GS_NOW:
                        vis[e.name] = outs
                        continue
                    if kind == _TIMED:
                        fresh = self._job_done(e, n, outs, dt, fresh)
                        continue
                    if fresh is None:  # GS_LATE
                        fresh = {}
                    fresh[e.name] = outs
                later = e.after
                if later == 1:
                    nxt.append((e.name, outs))
                elif n + later in pending:
                    pending[n + later].append((e.name, outs))
                else:
                    pending[n + later] = [(e.name, outs)]
        except BaseException:  # a failed tick: its 1-tick results stay due at n + 1,
            if nxt:            # so visible() shows the values of tick n, as before it
                pending.setdefault(n + 1, []).extend(nxt)
                nxt.clear()
            raise
        self.tick = n + 1
        if not self.tick % _FOLD_EVERY:  # step times into their figures, memory bounded
            for s in self.slots.values():
                s.step_times.flush()

    def _job_done(self, e: _Due, n: int, outs: dict, wall: float, fresh: dict | None):
        """Rule (P) after a timed slot's step at n: a group member's outputs to the members
        after it at once; the job's outputs, once its last member has stepped, visible at
        n + max(a, E) (at once for a = E = 0, and to the later members for a latency and
        E = 0, as without a model); nothing of an abandoned job (A). Returns ``fresh``."""
        job = e.job
        if job.group:
            fresh = {} if fresh is None else fresh
            fresh[e.name] = outs
        finished = job.done(e, n, outs, wall)
        if finished is None:
            return fresh
        E, published = finished
        for d, o in published:
            v = max(d.shown, E)
            if v == 0:
                self._visible[d.name] = o
                continue
            if E == 0 and d.base == GS_LATE:
                fresh = {} if fresh is None else fresh
                fresh[d.name] = o
            self._schedule.setdefault(n + v, []).append((d.name, o))
        return fresh

    def _send(self, e: _Due, n: int, t: float, h: float, inputs: dict) -> None:
        """Rule (W): gather the member's sample; after the unit's last, send the job."""
        r = e.remote
        r.sample[e.name] = dict(inputs)
        if e.name != r.last:
            return
        r.started = n
        try:
            r.worker.send(r.job.jobs - 1, t, h, r.sample)
        except WorkerDied as exc:
            raise ComponentError(e.name, "step", t, exc) from exc
        r.sample = {}

    def _poll(self, m: int) -> None:
        """Rule (W) at tick m, before publishing: each reply found now is published by (P)
        from its release s at max(V(s), m); its members show it as stepped at m."""
        for r in self._remotes:
            t = self.time_of(r.started)
            try:
                reply = r.worker.poll()
            except WorkerDied as exc:
                raise ComponentError(r.worker.names[0], "step", t, exc) from exc
            if reply is None:
                continue
            if reply[0] == "error":
                raise ComponentError(reply[2], "step", t, RuntimeError(reply[3]))
            _, _, outs, w0, w1 = reply
            E, published = r.job.arrived(m, [(e, outs[e.name]) for e in r.entries], w1 - w0)
            for d, o in published:
                if self.strict:
                    self._published(d.slot, o)
                d.slot.calls += 1
                d.slot.last_outputs, d.slot.last_step_tick = o, m
                d.add_time(w1 - w0)
                self._schedule.setdefault(r.started + max(d.shown, E), []).append((d.name, o))

    def inject_fault(self, name: str, tick: int, why: str) -> None:
        """Make component ``name`` fail at its first step at or after ``tick``."""
        self.faults[name] = (tick, why)

    def _check_fault(self, s: Slot, n: int, t: float) -> None:
        """Raise the scenario's fault of ``s`` once its tick has come."""
        fault = self.faults.get(s.name)
        if fault is not None and n >= fault[0]:
            raise ComponentError(s.name, "step", t, RuntimeError(fault[1]))

    def time_of(self, n: int) -> float:
        """Seconds at tick n, from integer nanoseconds (see the module docstring)."""
        return (n * self._h0_ns) / 1e9

    def visible(self, name: str, output: str) -> np.ndarray:
        """The value of ``name.output`` visible at the current tick (after publishing)."""
        return self.outputs(name)[output]

    def outputs(self, name: str) -> dict:
        """Every output of ``name`` visible at the current tick (after publishing): the
        mapping the master passes on (the component's, or at tick 0 the master's copy of
        its initial outputs), shared: the caller reads it and never changes it."""
        if self._next or self.tick in self._schedule:
            self._publish_due()
        return self._visible[name]

    def run(self, ticks: int, observers=()) -> int:
        """Run up to ``ticks`` base ticks from the current one, told to ``observers``.

        An observer (libcosim's observer is the model) has three methods, each given the
        master: ``initialized`` once before the first of these ticks (the values of the
        current tick visible), ``tick_done`` after each tick (``master.tick`` is then the
        number of ticks done; a true return value ends the run after that tick) and
        ``finished`` once at the end, also when a tick or an observer raised (the exception
        then goes on). Observers are told in their order. Returns the ticks run."""
        observers = tuple(observers)
        done = 0
        try:
            for o in observers:
                o.initialized(self)
            tick_done = [o.tick_done for o in observers]
            step = self.step_tick
            for _ in range(ticks):
                step()
                done += 1
                stop = False
                for f in tick_done:
                    if f(self):
                        stop = True
                if stop:
                    break
        finally:
            for o in observers:
                o.finished(self)
        return done

    def terminate(self) -> None:
        for r in self._remotes:
            r.worker.stop()
        for s in self.slots.values():
            s.component.terminate()


def _worker_timing(timing: Timing | None) -> Timing:
    """A worker's unit: the model of rule (W), with the configured policy (default skip)."""
    if timing is None:
        return Timing(WorkerClock())
    return Timing(WorkerClock(), timing.overrun, timing.seed)


def _real(model) -> bool:
    """Whether a model may stand for a worker's real time (rule (W)): measured at scale 1,
    or an execution time of 0 (a table with ``worker`` alone)."""
    if model.measured:
        return getattr(model, "scale", 1.0) == 1.0
    return getattr(model, "seconds", None) == 0.0
