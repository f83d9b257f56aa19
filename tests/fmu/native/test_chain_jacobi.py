"""The native chain's Jacobi members, a time-reading member's start value and its time, on
two toy laws whose outputs say when they were computed: a clock (y = its time, no period, no
state) and a copy (y = u, 1 ms). Evaluated by casadi itself, tick by tick, against the values
Duet's master shows (fmu.system.master's rules, written out per tick)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from fixtures.native_reference import run
from fmu.component import Variable
from fmu.native import NativeLaw
from fmu.native.chain import native_chain_law

H0_NS = 1_000_000  # the base step, 1 ms, in nanoseconds
CLOCK_START, COPY_START = -1.0, -2.0  # declared starts, visible only if nothing replaced them


def _t(n: int) -> float:
    """The master's time of tick n: (n h0_ns) / 1e9."""
    return (n * H0_NS) / 1e9


def _master_end(n: int) -> float:
    """What the master hands a 1-tick member at tick n as its step's end: t + h."""
    t = _t(n)
    return t + (_t(n + 1) - t)


def clock_law() -> NativeLaw:
    t = ca.SX.sym("t")
    return NativeLaw(name="clock", step=ca.Function("clock_step", [t], [t], ["t"], ["y"]),
                     roles={"t": ("time", "time")}, outputs={"y": ("output", "y")},
                     period=None, initial_state={},
                     variables=(Variable("y", "output", 1, "s", "its time",
                                         start=CLOCK_START),))


def copy_law() -> NativeLaw:
    u = ca.SX.sym("u")
    return NativeLaw(name="copy", step=ca.Function("copy_step", [u], [u], ["u"], ["y"]),
                     roles={"u": ("input", "u")}, outputs={"y": ("output", "y")},
                     period=1e-3, initial_state={},
                     variables=(Variable("u", "input", 1, "s", "a time"),
                                Variable("y", "output", 1, "s", "u", start=COPY_START)))


KINDS = ("clock", "late", "now")
FEED = [("clock", "y", "late", "u"), ("late", "y", "now", "u")]


def _chain(jacobi) -> list[np.ndarray]:
    law = native_chain_law(KINDS, [1e-3] * 3, 1e-3, FEED,
                           laws=[clock_law(), copy_law(), copy_law()], jacobi=jacobi)
    outs = [v.name for v in law.variables if v.causality == "output"]
    assert outs == ["clock.y", "late.y", "now.y"]
    ignored = {"late.u": [9.0], "now.u": [9.0]}  # fed inside: the chain never reads them
    return run(law, [ignored] * 40)


def test_jacobi_members_are_seen_from_the_next_tick_and_the_clock_from_its_start():
    """clock and late Jacobi, now Gauss-Seidel: at tick n, late reads the clock as the master
    shows it before the tick (its step at n - 1 ended at t_n; at tick 0 its value at the
    start, 0, not the declared start), now reads late's value before the tick (late's copy
    at n - 1, its declared start at 0)."""
    rows = _chain(["clock", "late"])
    for n, (clock, late, now) in enumerate(rows):
        assert clock == _master_end(n)
        assert late == (_master_end(n - 1) if n else 0.0)
        assert now == (_master_end(n - 2) if n >= 2 else 0.0 if n == 1 else COPY_START)


def test_gauss_seidel_members_see_those_before_them_at_once():
    rows = _chain([])
    for n, row in enumerate(rows):
        assert list(row) == [_master_end(n)] * 3


@pytest.mark.parametrize("n", [0, 1, 8, 12, 99, 100, 11994, 11997, 12000])
def test_the_time_is_the_masters_to_the_bit(n):
    """Ticks where (n + 1) h0 and the master's t + h differ in the last bit (8, 12, 11994,
    11997), and others."""
    if n in (8, 12, 11994, 11997):
        assert (n + 1) * 1e-3 != _master_end(n)
    law = native_chain_law(["clock"], [1e-3], 1e-3, laws=[clock_law()])
    state = {s: np.asarray(x, float) for s, x in law.initial_state.items()}
    state["n"] = np.array([float(n)])
    args = {k: state[t] for k, (role, t) in law.roles.items()}
    got = law.step.call(args)
    assert float(got["clock_y_next"]) == _master_end(n)


def test_a_jacobi_member_must_be_a_member():
    with pytest.raises(ValueError, match="Jacobi member tick is not a member"):
        native_chain_law(["clock"], [1e-3], 1e-3, laws=[clock_law()], jacobi=["tick"])
