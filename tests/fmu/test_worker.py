"""Components computed in a worker (rule (W) of fmu.system.master): with a scripted worker
whose replies are found a chosen number of ticks after each release, every value visible at
every tick against the closed form v_j = s_j + max(a, D_j); with real worker processes, a
component that fails or whose process dies fails the run naming it."""

import math
import os
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmu.component import Component, Variable
from fmu.system.execution import Constant, Measured, Timing
from fmu.system.master import ComponentError, Connection, Master, Slot

from .test_execution_timing import Probe

H0 = 1e-3


class Clock(Component):
    """Output k: at period 1 the value visible at tick n is n."""

    variables = (Variable("k", "output"),)

    def initialize(self):
        self._out = {"k": np.zeros(1)}

    def do_step(self, t, h):
        self._out = {"k": np.array([round((t + h) / H0) * 1.0])}

    def get_outputs(self):
        return self._out


class Echo(Component):
    """y = [x, calls]: the clock's value at its release and its own count of steps."""

    variables = (Variable("x", "input"), Variable("y", "output", 2))

    def initialize(self):
        self.calls = 0
        self._out = {"y": np.array([-1.0, 0.0])}

    def do_step(self, t, h):
        self.calls += 1
        self._out = {"y": np.array([self.inputs["x"][0], float(self.calls)])}

    def get_outputs(self):
        return self._out


class Scripted:
    """A worker in this process whose j-th reply is found at the D_j-th look after its
    release (the master looks once a tick: at tick s + D_j)."""

    delays: list = []

    def __init__(self, name, members, links):
        self.names = [n for n, _ in members]
        self.members, self.links, self.looks, self.reply = members, links, 0, None

    def start(self):
        self.comps = [(n, build()) for n, build in self.members]
        for _, c in self.comps:
            c.initialize()

    def send(self, job, t, h, inputs):
        outs = {}
        for name, comp in self.comps:
            fed = {i: outs[src][o] for src, o, tgt, i in self.links if tgt == name}
            comp.take_inputs({**inputs[name], **fed})
            comp.do_step(t, h)
            outs[name] = comp.get_outputs()
        self.reply = ("done", job, outs, 0.0, 1e-4)
        self.looks = self.delays[job % len(self.delays)]

    def poll(self):
        if self.reply is None:
            return None
        self.looks -= 1
        if self.looks:
            return None
        reply, self.reply = self.reply, None
        return reply

    def stop(self):
        pass


def closed_form(p, a, policy, D, N):
    """Job j starts at s_j, its reply is found at m_j = s_j + D_j, it is visible from
    v_j = s_j + max(a, D_j); the next starts at the first release at or after m_j,
    s_(j+1) = p ceil(m_j / p), with the sample of its own release, or under queue of the
    first release r = s_j + p that fell while j ran (s_j + p < m_j). Returns the value seen
    at each tick (the latest job with v_j <= n: (r_j, j + 1)) and the (r, s, m, v) of every
    job."""
    jobs, s, r = [], 0, 0
    while s < N:
        m = s + D[len(jobs) % len(D)]
        jobs.append((r, s, m, s + max(a, m - s)))
        nxt = p * math.ceil(m / p)
        r = s + p if policy == "queue" and s + p < m else nxt
        s = nxt
    seen = []
    for n in range(N):
        done = [j for j, (_, _, m, v) in enumerate(jobs) if v <= n and m < N]
        seen.append((float(jobs[done[-1]][0]), float(done[-1] + 1)) if done else (-1.0, 0.0))
    return seen, [j for j in jobs if j[2] < N]


@settings(max_examples=150, deadline=None)
@given(p=st.integers(1, 6), vis=st.sampled_from(["period", "next_tick", "latency"]),
       lat=st.integers(1, 12), policy=st.sampled_from(["skip", "queue"]),
       delays=st.lists(st.integers(1, 15), min_size=1, max_size=6), N=st.integers(1, 80))
def test_a_reply_found_at_m_is_visible_at_the_later_of_its_rule_and_m(p, vis, lat, policy,
                                                                       delays, N):
    latency = lat if vis == "latency" else 0
    visible = "next_tick" if vis == "next_tick" else "period"
    a = latency or (1 if visible == "next_tick" else p)
    Scripted.delays = delays
    probe = Probe(2)
    m = Master(H0, [Slot("clock", Clock(), 1),
                    Slot("echo", Echo(), p, visible, latency, worker=True, build=Echo,
                         timing=Timing(Measured(), policy)),
                    Slot("probe", probe, 1)],
               [Connection("clock", "k", "echo", "x"), Connection("echo", "y", "probe", "x")],
               make_worker=Scripted)
    m.initialize()
    m.run(N)
    seen, jobs = closed_form(p, a, policy, delays, N)
    assert probe.seen == seen
    log = m.jobs["echo"].log
    assert list(zip(log["release"], log["start"], log["finish"], log["visible"],
                    strict=True)) == jobs
    figures = m.jobs["echo"].figures()
    assert figures["model"] == "worker (measured)" and figures["bit_identical"] is False
    assert figures["unfinished"] == int(m.jobs["echo"].jobs > len(jobs))


def test_a_gauss_seidel_group_shares_one_worker_and_appears_together():
    Scripted.delays = [3, 1, 7]
    e1, e2 = Echo(), Echo2()
    p1, p2 = Probe(2), Probe(3)
    m = Master(H0, [Slot("clock", Clock(), 1), Slot("e1", e1, 4, worker=True, build=Echo),
                    Slot("e2", e2, 4, worker=True, build=Echo2), Slot("p1", p1, 1),
                    Slot("p2", p2, 1)],
               [Connection("clock", "k", "e1", "x"), Connection("e1", "y", "e2", "x2"),
                Connection("e1", "y", "p1", "x"), Connection("e2", "y", "p2", "x")],
               order=["e1", "e2"], make_worker=Scripted)
    m.initialize()
    m.run(30)
    # Gauss-Seidel members are seen at once without a model (a = 0): v_j = m_j; jobs at
    # 0 (found at 3), 4 (at 5), 8 (at 15), 16 (at 19), 20 (at 21), 24 (at 31: never)
    starts = {3: 0, 5: 4, 15: 8, 19: 16, 21: 20}
    v1, v2, calls, r = (-1.0, 0.0), (-1.0, 0.0, 0.0), 0, None
    for n in range(30):
        if n in starts:
            calls += 1
            r = float(starts[n])
            v1, v2 = (r, float(calls)), (r, float(calls), float(calls))
        assert p1.seen[n] == v1 and p2.seen[n] == v2, n
    assert list(m.jobs) == ["e1+e2"] and m.jobs["e1+e2"].figures()["unfinished"] == 1


class Echo2(Echo):
    """y = [x2[0], x2[1], calls]: an Echo of an Echo."""

    variables = (Variable("x2", "input", 2), Variable("y", "output", 3))

    def initialize(self):
        self.calls = 0
        self._out = {"y": np.array([-1.0, 0.0, 0.0])}

    def do_step(self, t, h):
        self.calls += 1
        self._out = {"y": np.append(self.inputs["x2"], float(self.calls))}


class Fails(Echo):
    """Raises at its third step."""

    def do_step(self, t, h):
        super().do_step(t, h)
        if self.calls == 3:
            raise RuntimeError("solver diverged")


class Dies(Echo):
    """Ends its process at its third step."""

    def do_step(self, t, h):
        super().do_step(t, h)
        if self.calls == 3:
            os._exit(7)


class Slowly:
    """An observer that gives the worker time (the test never asserts on it)."""

    def initialized(self, master):
        pass

    def tick_done(self, master):
        time.sleep(0.002)

    def finished(self, master):
        pass


@pytest.mark.parametrize("kind, why", [(Fails, "solver diverged"), (Dies, "exit code 7")])
def test_a_worker_that_fails_or_dies_fails_the_run_naming_the_component(kind, why):
    m = Master(H0, [Slot("clock", Clock(), 1), Slot("mpc", kind(), 10, worker=True, build=kind),
                    Slot("probe", Probe(2), 1)],
               [Connection("clock", "k", "mpc", "x"), Connection("mpc", "y", "probe", "x")])
    m.initialize()
    try:
        with pytest.raises(ComponentError) as err:
            m.run(5000, [Slowly()])
    finally:
        m.terminate()
    assert err.value.component == "mpc" and err.value.phase == "step"
    assert why in str(err.value)
    assert err.value.time == pytest.approx(0.02)  # the third job's release


def test_a_worker_is_refused_abort_and_a_simulated_model():
    def master(timing):
        return Master(H0, [Slot("clock", Clock(), 1),
                           Slot("echo", Echo(), 10, worker=True, build=Echo, timing=timing)],
                      [Connection("clock", "k", "echo", "x")])

    with pytest.raises(ValueError, match="abort"):
        master(Timing(Measured(), "abort"))
    with pytest.raises(ValueError, match="real one"):
        master(Timing(Constant(0.05)))
    with pytest.raises(ValueError, match="real one"):
        master(Timing(Measured(2.0)))
