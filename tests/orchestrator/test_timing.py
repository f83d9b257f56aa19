"""Step-time storage: quantiles against numpy's on the same samples, and memory that does not
grow with the run's length (the master's timing of every component step)."""

from __future__ import annotations

import tracemalloc

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fmu.component import Component, Variable
from fmu.system.master import Connection, Master, Slot
from fmu.system.step_times import BINS_PER_DECADE, SERIES_MAX, StepTimes

BIN = 10 ** (1 / BINS_PER_DECADE)  # ratio of one bin's edges


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 5000), st.floats(-13, -2), st.floats(0.01, 1.5), st.integers(0, 2**31))
def test_quantiles_within_one_bin_of_numpy(n, mu, sigma, seed):
    """Step times from 10 ns up (the histogram's range) with medians of 2 us to 0.1 s."""
    x = np.random.default_rng(seed).lognormal(mu, sigma, n).clip(1e-8, 1e2)
    t = StepTimes()
    for v in x:
        t.add(float(v))
    for q in (0.0, 0.5, 0.99, 1.0):
        # the sample of rank q (n - 1) in numpy's "lower" convention, which the histogram's
        # bin holds
        want = np.quantile(x, q, method="lower")
        got = t.quantile(q)
        assert want / BIN <= got <= want * BIN, (q, want, got)
    assert t.count == n and t.max == x.max() and t.min == x.min()
    assert np.isclose(t.total, x.sum(), rtol=1e-12)


def test_misses_and_series_are_exact():
    t = StepTimes(budget=1e-3)
    x = np.linspace(1e-4, 3e-3, 20_001)
    for v in x:
        t.add(float(v))
    assert t.misses == int(np.sum(x > 1e-3))
    s = t.series
    assert len(s) <= SERIES_MAX and np.array_equal(s, x[:: t.every][: len(s)])
    assert len(s) * t.every >= len(x) - t.every  # evenly spread over the whole run


class _Counter(Component):
    variables = (Variable("u", "input", 3), Variable("y", "output", 3))

    def initialize(self):
        self._out = {"y": np.zeros(3)}

    def do_step(self, t, h):
        self._out = {"y": self.inputs["u"] + 1.0}

    def get_outputs(self):
        return self._out


def _master(delay: int = 0) -> Master:
    slots = [Slot("a", _Counter(), 1), Slot("b", _Counter(), 3)]
    conns = [Connection("a", "y", "b", "u", delay), Connection("b", "y", "a", "u")]
    m = Master(1e-3, slots, conns)
    m.initialize()
    return m


def _fold(m: Master) -> None:
    for s in m.slots.values():
        assert s.step_times.total > 0


def test_master_memory_does_not_grow_with_the_run():
    """After a warm-up past the series' size, 30 000 more ticks allocate nothing that
    stays (the old per-step lists grew by 32 B per component step: 1.3 MB here)."""
    for delay in (0, 4):
        m = _master(delay)
        m.run(3 * SERIES_MAX)
        tracemalloc.start()
        _fold(m)  # (the not yet folded steps, at most StepTimes.BATCH, are not compared)
        before = tracemalloc.take_snapshot()
        m.run(30_000)
        _fold(m)
        after = tracemalloc.take_snapshot()
        tracemalloc.stop()
        grown = sum(d.size_diff for d in after.compare_to(before, "filename"))
        assert grown < 20_000, f"delay {delay}: {grown} B kept after 30 000 ticks"
        assert m.slots["a"].step_times.count == 3 * SERIES_MAX + 30_000
