"""Execution-time models and overrun policies in the master (rules (R) to (A) of
fmu.system.master), against a direct event simulation of the rules written here: every value
visible at every tick, every call's (t, h), every job's release, start and visibility."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmu.component import Component, Variable
from fmu.system.execution import Constant, LogNormal, Measured, Normal, Timing, Trace, Uniform
from fmu.system.master import Connection, Master, Slot

H0 = 1e-3


class Clock(Component):
    """Output: the steps taken; at period 1 (Jacobi) the value visible at tick n is n."""

    variables = (Variable("k", "output"),)

    def initialize(self):
        self.n = 0
        self._out = {"k": np.zeros(1)}

    def do_step(self, t, h):
        self.n += 1
        self._out = {"k": np.array([float(self.n)])}

    def get_outputs(self):
        return self._out


class Echo(Component):
    """y = [x..., calls]: its input and its own count of steps (its state, so an abandoned
    job's step is undone by restoring it); records the (t, h) of every call."""

    variables = (Variable("x", "input", 1), Variable("y", "output", 2))

    def initialize(self):
        self.calls, self.steps = 0, []
        self._out = {"y": np.append(np.full(self.variables[1].size - 1, -1.0), 0.0)}

    def do_step(self, t, h):
        self.steps.append((round(t / H0), round(h / H0)))
        self.calls += 1
        self._out = {"y": np.append(self.inputs["x"], float(self.calls))}

    def get_outputs(self):
        return self._out

    def law_state(self):
        return {"calls": self.calls}

    def set_law_state(self, state):
        self.calls = state["calls"]


class Echo2(Echo):
    """An Echo of an Echo: y = [x0, x1, calls]."""

    variables = (Variable("x", "input", 2), Variable("y", "output", 3))


class Forgetful(Echo):
    """An Echo that cannot save its state."""

    law_state = Component.law_state


class Probe(Component):
    """Records, at every tick, the value of its input visible then."""

    def __init__(self, size):
        self.variables = (Variable("x", "input", size), Variable("z", "output"))
        super().__init__()

    def initialize(self):
        self.seen = []

    def do_step(self, t, h):
        self.seen.append(tuple(self.inputs["x"]))

    def get_outputs(self):
        return {"z": np.zeros(1)}


def durations(ticks, halves):
    """Execution times in seconds whose ceiling in ticks is ``ticks`` (a half tick less
    where ``halves`` says so, which still rounds up to the same tick)."""
    return tuple((k - 0.5 * (hv and k > 0)) * H0 for k, hv in zip(ticks, halves, strict=True))


def shown_after(p, visible, latency):
    """Rule (V) restated: latency, else 1 for next_tick, else the period."""
    return latency if latency else (1 if visible == "next_tick" else p)


def reference(p, a, policy, E, N):
    """A direct event simulation of one component of period p (outputs shown a ticks after
    its step without a model), fed by the clock, with execution times E[j mod len] ticks:
    the value seen at each tick, the (t, h) of each call and each job's (release, start,
    visible)."""
    shown, events, seen, steps, jobs = (-1.0, 0.0), {}, [], [], []
    busy, waiting, calls, j, skipped, overruns, aborted = 0, None, 0, 0, 0, 0, 0
    for n in range(N):
        shown = events.pop(n, shown)
        seen.append(shown)
        if n % p:
            continue
        if n < busy:
            if policy == "queue" and waiting is None:
                waiting = n
            else:
                skipped += 1
            continue
        r = n
        if waiting is not None:
            r, waiting = waiting, None
            skipped += 1
        e = E[j % len(E)]
        j += 1
        steps.append((n, p))
        overruns += e > p
        if policy == "abort" and e > p:
            aborted += 1
            jobs.append((r, n, None))
            continue
        calls += 1
        busy = n + e
        v = n + max(a, e)
        events[v] = (float(r), float(calls))
        jobs.append((r, n, v))
    return seen, steps, jobs, (skipped, overruns, aborted)


def run_one(p, visible, latency, policy, secs, N):
    clock, echo, probe = Clock(), Echo(), Probe(2)
    timing = Timing(Trace(secs, "test"), policy)
    m = Master(H0, [Slot("clock", clock, 1), Slot("echo", echo, p, visible, latency,
                                                    timing=timing), Slot("probe", probe, 1)],
               [Connection("clock", "k", "echo", "x"), Connection("echo", "y", "probe", "x")])
    m.initialize()
    m.run(N)
    return m, echo, probe


@settings(max_examples=150, deadline=None)
@given(p=st.integers(1, 6), vis=st.sampled_from(["period", "next_tick", "latency"]),
       lat=st.integers(1, 12), policy=st.sampled_from(["skip", "queue", "abort"]),
       ticks=st.lists(st.integers(0, 15), min_size=1, max_size=6),
       halves=st.lists(st.booleans(), min_size=6, max_size=6), N=st.integers(1, 80))
def test_every_visible_value_every_call_and_every_job_follow_the_rules(p, vis, lat, policy,
                                                                      ticks, halves, N):
    latency = lat if vis == "latency" else 0
    visible = "next_tick" if vis == "next_tick" else "period"
    m, echo, probe = run_one(p, visible, latency, policy, durations(ticks, halves[:len(ticks)]),
                             N)
    seen, steps, jobs, counts = reference(p, shown_after(p, visible, latency), policy, ticks, N)
    assert probe.seen == seen
    assert echo.steps == steps  # one period per job, at its start
    job = m.jobs["echo"]
    assert list(zip(job.log["release"], job.log["start"], job.log["visible"],
                    strict=True)) == jobs
    assert (job.skipped, job.overruns, job.aborted) == counts
    lat_ticks = sorted(v - r for r, _, v in jobs if v is not None)
    figures = job.figures()
    if lat_ticks:
        assert figures["latency_ms"]["max"] == pytest.approx(lat_ticks[-1])  # ticks of 1 ms
        assert figures["latency_ms"]["p50"] == pytest.approx(
            lat_ticks[math.ceil(0.5 * len(lat_ticks)) - 1])
    assert ("aborted" in figures) == (policy == "abort")


def reference_group(p, policy, E, N, own, lat2):
    """Two members in the order (echo e1 <- clock, e2 <- e1; e2 with a latency of lat2
    ticks, 0: none), period p, with one job for the group (``own`` False) or a model for e1
    alone (``own`` True, e2 then steps at every release on e1's output visible when it
    steps): the values the probes (Jacobi: they read before the order steps) see at each
    tick."""
    V = {1: (-1.0, 0.0), 2: (-1.0, -1.0, 0.0)}
    events, seen = {}, []
    busy, waiting, c1, c2, j = 0, None, 0, 0, 0
    for n in range(N):
        for k, v in events.pop(n, []):
            V[k] = v
        seen.append((V[1], V[2]))
        if n % p:
            continue
        out1, e = None, 0
        if n < busy:
            if policy == "queue" and waiting is None:
                waiting = n
        else:
            r = n
            if waiting is not None:
                r, waiting = waiting, None
            e = E[j % len(E)]
            j += 1
            if not (policy == "abort" and e > p):
                c1 += 1
                out1, busy = (float(r), float(c1)), n + e
        if own:
            if out1 is not None and e == 0:
                V[1] = out1  # seen at once by e2, by the probes from n + 1
            elif out1 is not None:
                events.setdefault(n + e, []).append((1, out1))
            c2 += 1
            show(events, V, n, lat2, 2, (*V[1], float(c2)))
        elif out1 is not None:  # the group's job: e2 on e1's fresh output
            c2 += 1
            show(events, V, n, e, 1, out1)
            show(events, V, n, max(lat2, e), 2, (*out1, float(c2)))
    return seen


def show(events, V, n, after, k, value):
    """Member k's value seen at once (after = 0) or from tick n + after."""
    if after:
        events.setdefault(n + after, []).append((k, value))
    else:
        V[k] = value


@settings(max_examples=100, deadline=None)
@given(p=st.integers(1, 5), policy=st.sampled_from(["skip", "queue", "abort"]),
       ticks=st.lists(st.integers(0, 12), min_size=1, max_size=5), N=st.integers(1, 60),
       own=st.booleans(), lat2=st.sampled_from([0, 0, 1, 2, 7]))
def test_a_gauss_seidel_group_computes_in_order_and_appears_together(p, policy, ticks, N, own,
                                                                    lat2):
    clock, e1, e2, p1, p2 = Clock(), Echo(), Echo2(), Probe(2), Probe(3)
    timing = Timing(Trace(durations(ticks, [False] * len(ticks)), "test"), policy)
    m = Master(H0, [Slot("clock", clock, 1), Slot("e1", e1, p, timing=timing if own else None),
                    Slot("e2", e2, p, latency=lat2), Slot("p1", p1, 1), Slot("p2", p2, 1)],
               [Connection("clock", "k", "e1", "x"), Connection("e1", "y", "e2", "x"),
                Connection("e1", "y", "p1", "x"), Connection("e2", "y", "p2", "x")],
               order=["e1", "e2"], order_timing=None if own else timing)
    m.initialize()
    m.run(N)
    expected = reference_group(p, policy, ticks, N, own, lat2)
    assert list(zip(p1.seen, p2.seen, strict=True)) == expected


@pytest.mark.parametrize("visible, latency, order", [
    ("period", 0, None), ("next_tick", 0, None), ("period", 7, None),
    ("period", 0, ["echo", "clock"]), ("period", 3, ["echo"]), ("period", 3, ["echo", "probe"]),
    ("period", 0, ["clock", "echo", "probe"])])
def test_an_execution_time_of_zero_changes_nothing(visible, latency, order):
    def run(timing, order_timing=None):
        clock, echo, probe = Clock(), Echo(), Probe(2)
        m = Master(H0, [Slot("clock", clock, 1), Slot("echo", echo, 4, visible, latency,
                                                        timing=timing), Slot("probe", probe, 1)],
                   [Connection("clock", "k", "echo", "x"),
                    Connection("echo", "y", "probe", "x")], order=order,
                   order_timing=order_timing)
        m.initialize()
        m.run(50)
        return probe.seen, echo.steps

    zero = Timing(Constant(0.0), "abort")
    assert run(zero) == run(None)
    if order == ["echo"]:
        assert run(None, zero) == run(None)


def test_abort_is_refused_for_a_component_that_cannot_restore_its_state():
    slots = [Slot("clock", Clock(), 1),
             Slot("f", Forgetful(), 5, timing=Timing(Constant(0.01), "abort"))]
    with pytest.raises(ValueError, match="component f: overrun = 'abort' restores"):
        Master(H0, slots, [Connection("clock", "k", "f", "x")])
    slots[1].timing = Timing(Constant(0.01), "skip")  # skip needs no state
    Master(H0, slots, [Connection("clock", "k", "f", "x")])


def test_a_group_model_needs_an_order_of_one_period_without_models_of_its_own():
    def master(p2, own=None, order=("a", "b")):
        slots = [Slot("clock", Clock(), 1), Slot("a", Echo(), 4, timing=own),
                 Slot("b", Echo(), p2)]
        return Master(H0, slots, [Connection("clock", "k", "a", "x"),
                                  Connection("clock", "k", "b", "x")], order=list(order),
                      order_timing=Timing(Constant(0.01)))
    master(4)
    with pytest.raises(ValueError, match="share one period"):
        master(2)
    with pytest.raises(ValueError, match="a has a model of its own"):
        master(4, Timing(Constant(0.01)))
    with pytest.raises(ValueError, match="needs an order"):
        master(4, order=())


def test_each_distribution_against_its_closed_form_and_streams_apart():
    rng = Timing(Constant(0.0), seed=3).stream("mpc")
    n = 40_000
    tn = np.array([Normal(0.0, 1.0).draw(rng, j, 0.0) for j in range(n)])
    assert tn.min() >= 0 and tn.mean() == pytest.approx(math.sqrt(2 / math.pi), rel=0.02)
    u = np.array([Uniform(0.1, 0.3).draw(rng, j, 0.0) for j in range(n)])
    assert u.min() >= 0.1 and u.max() <= 0.3 and u.mean() == pytest.approx(0.2, rel=0.01)
    ln = np.array([LogNormal(0.08, 0.5).draw(rng, j, 0.0) for j in range(n)])
    assert np.median(ln) == pytest.approx(0.08, rel=0.02)
    assert np.log(ln).std() == pytest.approx(0.5, rel=0.02)
    assert [Trace((0.1, 0.2)).draw(None, j, 0.0) for j in range(3)] == [0.1, 0.2, 0.1]
    assert Measured(2.0).draw(None, 0, 0.25) == 0.5
    # a component's stream depends on the seed and its own name only
    a = Timing(Constant(0.0), seed=3).stream("mpc").normal(size=5)
    b = Timing(Constant(0.0), seed=3).stream("mpc").normal(size=5)
    c = Timing(Constant(0.0), seed=3).stream("contact_qp").normal(size=5)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("make, match", [
    (lambda: Constant(-0.1), "execution = -0.1"), (lambda: Constant(math.nan), "execution"),
    (lambda: Normal(0.1, -1.0), "std"), (lambda: Uniform(0.3, 0.1), "high"),
    (lambda: LogNormal(0.0, 0.5), "median"), (lambda: Trace(()), "no durations"),
    (lambda: Trace((0.1, -0.2)), "trace row 2"), (lambda: Measured(0.0), "scale"),
    (lambda: Timing(Constant(0.1), "drop"), "overrun = 'drop'")])
def test_bad_models_name_their_field(make, match):
    with pytest.raises(ValueError, match=match):
        make()
