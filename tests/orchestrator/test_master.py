"""Multi-rate semantics of the master, on synthetic components with known answers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from fmu.component import Component, Variable
from fmu.system.master import Connection, Master, Slot
from fmu.system.observer import EachTick


class Counter(Component):
    """Output: how many steps it has taken; records the times it was stepped at."""

    variables = (Variable("count", "output"),)

    def initialize(self):
        self.n, self.times = 0, []

    def do_step(self, t, h):
        self.times.append(t)
        self.steps = getattr(self, "steps", []) + [h]
        self.n += 1

    def get_outputs(self):
        return {"count": np.array([float(self.n)])}


class Probe(Component):
    """Records its input at every step (what it saw at t)."""

    variables = (Variable("x", "input"), Variable("y", "output"))

    def initialize(self):
        self.seen = []

    def do_step(self, t, h):
        self.seen.append(float(self.inputs["x"][0]))

    def get_outputs(self):
        return {"y": self.inputs["x"].copy()}


def test_a_10_hz_component_steps_100_times_in_10_s_at_its_ticks():
    c = Counter()
    m = Master(1e-3, [Slot("slow", c, 100), Slot("fast", Counter(), 1)], [])
    m.initialize()
    m.run(10_000)
    assert m.tick * m.h0 == 10.0 and m.tick == 10_000
    assert c.n == 100 and m.slots["fast"].calls == 10_000
    # Integer nanoseconds, as libcosim: t_k = (k 10^8 ns) / 1e9, the nearest double to k/10.
    np.testing.assert_array_equal(np.array(c.times), np.arange(100) / 10)


@settings(max_examples=60, deadline=None)
@given(base_ns=st.integers(1, 10**8), period=st.integers(1, 500), steps=st.integers(1, 40))
def test_each_step_ends_exactly_where_the_next_begins(base_ns, period, steps):
    c = Counter()
    m = Master(base_ns / 1e9, [Slot("c", c, period)], [])
    m.initialize()
    m.run(period * steps)
    t, h = np.array(c.times), np.array(c.steps)
    np.testing.assert_array_equal(t[1:], t[:-1] + h[:-1])  # t + h is the next time point
    np.testing.assert_array_equal(t, np.arange(steps) * period * base_ns / 1e9)


@pytest.mark.parametrize("delay", [0, 1, 37])
def test_held_values_follow_the_jacobi_rule_and_delays_shift_by_whole_ticks(delay):
    c, p = Counter(), Probe()
    m = Master(1e-3, [Slot("slow", c, 100), Slot("probe", p, 1)],
               [Connection("slow", "count", "probe", "x", delay)])
    m.initialize()
    m.run(1000)
    n = np.arange(1000) - delay  # the probe at tick n reads slow.count visible at n - d
    # Visible value: k steps done and published, the k-th at tick 100 (k - 1) + 100.
    expected = np.where(n >= 0, np.floor(np.maximum(n, 0) / 100.0), 0.0)
    np.testing.assert_array_equal(p.seen, expected)


def test_next_tick_visibility_and_latency_options():
    for visible, latency, first in (("next_tick", 0, 1), ("period", 30, 30),
                                    ("next_tick", 150, 150)):
        c, p = Counter(), Probe()
        m = Master(1e-3, [Slot("slow", c, 100, visible, latency), Slot("probe", p, 1)],
                   [Connection("slow", "count", "probe", "x")])
        m.initialize()
        m.run(400)
        seen = np.array(p.seen)
        assert np.argmax(seen > 0) == first
        assert seen[first + 100] == 2.0  # each later result arrives one period after


def test_gauss_seidel_order_is_as_configured():
    # a -> b -> c in a chain of probes fed by a counter: in the order (src, a, b), each sees
    # the value its predecessor produced at the same tick; in Jacobi it lags one tick a link.
    def build(order):
        src, a, b = Counter(), Probe(), Probe()
        m = Master(1.0, [Slot("src", src, 1), Slot("a", a, 1), Slot("b", b, 1)],
                   [Connection("src", "count", "a", "x"), Connection("a", "y", "b", "x")],
                   order=order)
        m.initialize()
        m.run(5)
        return a.seen, b.seen

    a, b = build(["src", "a", "b"])
    assert a == [1, 2, 3, 4, 5] and b == [1, 2, 3, 4, 5]
    a, b = build(["b", "a", "src"])  # reversed: each sees the previous tick's value
    assert a == [0, 1, 2, 3, 4] and b == [0, 0, 1, 2, 3]
    a, b = build(None)  # Jacobi
    assert a == [0, 1, 2, 3, 4] and b == [0, 0, 1, 2, 3]


def test_a_gauss_seidel_pipeline_with_latency_is_seen_at_once_inside_and_late_outside():
    # src -> a (same tick, in the order) -> probe (Jacobi): with a latency of 30 ticks on a,
    # a sees src's new count at once, and the probe sees a's output 30 ticks after a ran.
    src, a, probe = Counter(), Probe(), Probe()
    m = Master(1e-3, [Slot("src", src, 100), Slot("a", a, 100, latency=30),
                      Slot("probe", probe, 1)],
               [Connection("src", "count", "a", "x"), Connection("a", "y", "probe", "x")],
               order=["src", "a"])
    m.initialize()
    m.run(400)
    assert a.seen == [1, 2, 3, 4]  # the same tick's count
    seen = np.array(probe.seen)
    np.testing.assert_array_equal(np.flatnonzero(np.diff(seen)) + 1, [30, 130, 230, 330])
    assert seen[30] == 1 and seen[130] == 2


class DoubleIntegrator(Component):
    """x'' = u, exact zero-order-hold step; output x, v."""

    variables = (Variable("u", "input"), Variable("x", "output", 2))

    def initialize(self):
        self.s = np.array([1.0, 0.0])

    def do_step(self, t, h):
        Ad = np.array([[1.0, h], [0.0, 1.0]])
        Bd = np.array([0.5 * h * h, h])
        self.s = Ad @ self.s + Bd * self.inputs["u"][0]

    def get_outputs(self):
        return {"x": self.s.copy()}


class PD(Component):
    """u = -kp x - kd v, held between its steps."""

    variables = (Variable("x", "input", 2, start=(1.0, 0.0)), Variable("u", "output"))

    def initialize(self):
        self.u = 0.0

    def do_step(self, t, h):
        x = self.inputs["x"]
        self.u = -4.0 * x[0] - 3.0 * x[1]

    def get_outputs(self):
        return {"u": np.array([self.u])}


def test_sampled_data_loop_matches_the_closed_form_discrete_solution():
    plant, pd = DoubleIntegrator(), PD()
    m = Master(1e-3, [Slot("plant", plant, 1), Slot("pd", pd, 100)],
               [Connection("plant", "x", "pd", "x"), Connection("pd", "u", "plant", "u")])
    m.initialize()
    states = []
    m.run(5000, [EachTick(lambda mm: states.append(plant.s.copy()))])
    # Independent reference: the sampled loop over T = 0.1 s from the matrix exponential.
    # Under the Jacobi rule the command computed from x(t_k) is applied over
    # [t_k + T, t_k + 2T]: x_{k+1} = Phi x_k + Gam u_{k-1},  u_k = -K x_k,  u_{-1} = 0.
    T = 0.1
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    E = expm(np.block([[A, np.array([[0.0], [1.0]])], [np.zeros((1, 3))]]) * T)
    Phi, Gam = E[:2, :2], E[:2, 2]
    K = np.array([4.0, 3.0])
    x, u_prev = np.array([1.0, 0.0]), 0.0
    for k in range(50):
        u = -K @ x
        x = Phi @ x + Gam * u_prev
        u_prev = u
        np.testing.assert_allclose(states[100 * (k + 1) - 1], x, rtol=0, atol=1e-12)


def test_bad_periods_are_refused():
    with pytest.raises(ValueError, match="period"):
        Master(1e-3, [Slot("a", Counter(), 0)], [])
    for latency in (2.5, -1):
        with pytest.raises(ValueError, match="component a: latency must be a whole number"):
            Master(1e-3, [Slot("a", Counter(), 1, latency=latency)], [])
    with pytest.raises(ValueError, match="base step"):
        Master(0.0, [], [])


def test_periods_that_do_not_divide_each_other_are_exact():
    a, b = Counter(), Counter()
    m = Master(1e-3, [Slot("a", a, 3), Slot("b", b, 7)], [])
    m.initialize()
    m.run(2100)
    assert a.n == 700 and b.n == 300
    np.testing.assert_array_equal(np.round(np.array(b.times) / 1e-3), np.arange(300) * 7)


@pytest.mark.parametrize("mode", ["ac", "mpc_ac", "mpc_neso_ac", "empc_neso_ac",
                                  "mpc_neso_ac_literal"])
def test_stack_keeps_the_no_copy_contract(mode):
    """The master passes outputs on uncopied: under strict, every published array is
    read-only and checked for its declared size, so a component that changed an output after
    returning it, or an input it was given, or returned a wrong shape, would fail here
    (experiment A's stacks, through their first three MPC steps)."""
    from pathlib import Path

    from orchestrator.config import load
    from orchestrator.run import build_master

    root = Path(__file__).resolve().parents[2]
    cfg = load(root / "configs" / "experiment_a.toml", mode)
    m = build_master(cfg, strict=True)
    m.initialize()
    m.run(300)
    assert all(s.calls >= 3 for s in m.slots.values())
    m.terminate()


def _trace(periods, latencies, ticks, max_cycle=None, monkeypatch=None):
    """Counters at ``periods`` feeding a 1-tick probe each: every counter's step ticks and
    every probe's readings, with the master's table of due slots, or without it."""
    import fmu.system.master as master_module

    if max_cycle is not None:
        monkeypatch.setattr(master_module, "_MAX_CYCLE", max_cycle)
    slots, conns, counters, probes = [], [], [], []
    for k, (p, lat) in enumerate(zip(periods, latencies, strict=True)):
        c, q = Counter(), Probe()
        slots += [Slot(f"c{k}", c, p, latency=lat), Slot(f"p{k}", q, 1)]
        conns.append(Connection(f"c{k}", "count", f"p{k}", "x"))
        counters.append(c)
        probes.append(q)
    m = Master(1e-3, slots, conns)
    m.initialize()
    m.run(ticks)
    return [np.round(np.array(c.times) / 1e-3) for c in counters], [q.seen for q in probes]


@settings(max_examples=40, deadline=None)
@given(periods=st.lists(st.integers(1, 40), min_size=1, max_size=4),
       lat=st.lists(st.integers(0, 60), min_size=4, max_size=4),
       ticks=st.integers(1, 300))
def test_due_slots_and_held_values_follow_the_closed_form_with_and_without_the_table(
        periods, lat, ticks):
    """A counter of period p steps at 0, p, 2p, ... < N, and its probe at tick n reads k =
    the number of its steps published by n (the k-th visible at (k - 1) p + L, L the latency
    or p); the same with the table of due slots and with every period tested each tick."""
    lat = lat[:len(periods)]
    with pytest.MonkeyPatch.context() as mp:
        tabled = _trace(periods, lat, ticks)
        untabled = _trace(periods, lat, ticks, max_cycle=0, monkeypatch=mp)
    assert [list(x) for x in tabled[0]] == [list(x) for x in untabled[0]]
    assert tabled[1] == untabled[1]
    n = np.arange(ticks)
    for p, L, times, seen in zip(periods, lat, tabled[0], tabled[1], strict=True):
        np.testing.assert_array_equal(times, np.arange(0, ticks, p))
        shown = L or p
        expected = np.where(n >= shown, np.floor((n - shown) / p) + 1, 0.0)
        np.testing.assert_array_equal(seen, expected)


def test_periods_with_a_huge_common_multiple_run_untabled_and_exact():
    """Periods 97, 101 and 103 ticks have a cycle of a million ticks, more than the master
    tables: every slot then tests its period each tick, with the same exact times."""
    a, b, c = Counter(), Counter(), Counter()
    m = Master(1e-3, [Slot("a", a, 97), Slot("b", b, 101), Slot("c", c, 103)], [])
    m.initialize()
    assert m._cycle == 0  # not tabled
    m.run(5000)
    for comp, p in ((a, 97), (b, 101), (c, 103)):
        np.testing.assert_array_equal(np.round(np.array(comp.times) / 1e-3),
                                      np.arange(0, 5000, p))


def test_a_value_visible_after_a_tick_is_the_one_the_next_tick_reads():
    """``Master.visible`` and ``Master.outputs`` between ticks show what the next tick's
    inputs will be: the 1-tick slots' outputs of the tick just stepped, and a slow slot's
    once published."""
    c, p = Counter(), Probe()
    m = Master(1e-3, [Slot("fast", Counter(), 1), Slot("slow", c, 10), Slot("probe", p, 1)],
               [Connection("slow", "count", "probe", "x")])
    m.initialize()
    shown = []
    for _ in range(25):
        m.step_tick()
        shown.append((m.visible("fast", "count")[0], m.outputs("slow")["count"][0]))
    assert [f for f, _ in shown] == list(range(1, 26))
    assert [s for _, s in shown] == [float((k + 1) // 10) for k in range(25)]
    assert p.seen == [float(k // 10) for k in range(25)]


class Boom(Component):
    """Fails at its step at ``at`` seconds (and after)."""

    variables = (Variable("y", "output"),)
    at = 2e-3

    def initialize(self):
        pass

    def do_step(self, t, h):
        if t >= self.at - 1e-12:
            raise RuntimeError("boom")

    def get_outputs(self):
        return {"y": np.zeros(1)}


@pytest.mark.parametrize("how", ["raises", "injected"])
def test_a_tick_that_fails_midway_leaves_the_values_of_its_start_visible(how):
    """A counter steps before the failing slot in tick 2: after the ComponentError the
    values visible are still those of tick 2 (count 2), as the failed tick's results were
    never published; a retried tick 2 steps the counter again (4 steps, shown at tick 3)."""
    from fmu.system.master import ComponentError

    slots = [Slot("fast", Counter(), 1), Slot("b", Boom() if how == "raises" else Counter(), 1)]
    m = Master(1e-3, slots, [])
    m.initialize()
    if how == "injected":
        m.inject_fault("b", 2, "cut")
    with pytest.raises(ComponentError, match="'b' failed in step at t = 0.002 s"):
        m.run(5)
    assert m.tick == 2
    assert m.visible("fast", "count")[0] == 2.0 and m.outputs("fast")["count"][0] == 2.0
    m.faults.clear()
    Boom.at = math.inf
    try:
        m.step_tick()
    finally:
        Boom.at = 2e-3
    assert m.tick == 3 and m.visible("fast", "count")[0] == 4.0  # stepped at 2 twice
