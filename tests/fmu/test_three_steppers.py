"""One timing semantics, three steppers: random multi-rate systems run by Duet's master
(fmu.system.master), by an outer Jacobi master over Python chain FMUs (fmu.components.chain)
and over native chains (fmu.native.chain, its casadi step Function evaluated by casadi, as
the generated C evaluates it); every visible value compared at every tick.

A system: 1-5 components of random periods, ``visible`` and latencies, some of them in a
Gauss-Seidel order, their inputs fed by any component's outputs with delays of 0-4 ticks.
The chained systems are what an export makes of it (orchestrator.export.plan_chains): the
ordered components one chain in the order, each other component with ``visible =
"next_tick"`` or a latency a chain of its own, the rest stepped by the outer master itself;
connections inside a chain without delay are the chain's, every other one the outer
master's. Each component is an affine map of its inputs and its step count (distinct
coefficients per component), so a step at a wrong tick, a wrong input or a value shown at a
wrong tick changes the values. The native chain has no latencies: systems with one run
through the two Python steppers only.

1000 systems run through the Python steppers and the first 100 of them through the native
chain's casadi Function too (the suite's budget); the slow suite runs the other 900 through
it as well, and one system goes through the compiled C of its native chains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pytest

from fmu.component import Component, Variable
from fmu.components.chain import chain_kind, chain_of
from fmu.native import NativeLaw
from fmu.native.chain import native_chain_law
from fmu.system.master import Connection, Master, Slot

H0 = 1e-3
TICKS = 48
SYSTEMS, NATIVE = 1000, 100
INPUTS = ("u0", "u1", "u2")
OUTPUTS = ("y", "n")
WEIGHTS = (-0.5, -0.25, 0.0, 0.25, 0.5, 0.75)


class Affine(Component):
    """After its n-th step: y = c + k n + w0 u0 + w1 u1 + w2 u2 and n (its outputs before
    the first step: y = c, n = 0)."""

    coefficients: tuple[float, ...] = (0.0, 1.0, 0.0, 0.0, 0.0)  # c, k, w0, w1, w2

    def initialize(self):
        self.count = 0.0
        self._out = {"y": np.array([self.coefficients[0]]), "n": np.array([0.0])}

    def do_step(self, t, h):
        c, k, w0, w1, w2 = self.coefficients
        u = self.inputs
        self.count = self.count + 1.0
        y = c + k * self.count + w0 * u["u0"][0] + w1 * u["u1"][0] + w2 * u["u2"][0]
        self._out = {"y": np.array([y]), "n": np.array([self.count])}

    def get_outputs(self):
        return self._out


def affine_class(kind: str, coefficients, starts) -> type:
    """An Affine component of its own kind, coefficients and input starts."""
    variables = tuple(Variable(u, "input", description="an input", start=s)
                      for u, s in zip(INPUTS, starts, strict=True))
    variables += (Variable("y", "output", description="the affine map", start=coefficients[0]),
                  Variable("n", "output", description="steps taken"))
    return type(f"Affine_{kind}", (Affine,), {"kind": kind, "coefficients": tuple(coefficients),
                                               "variables": variables})


def affine_law(cls: type) -> NativeLaw:
    """The native law of an Affine class: the same sums in the same order, in casadi."""
    c, k, w0, w1, w2 = cls.coefficients
    count = ca.SX.sym("count")
    u = [ca.SX.sym(name) for name in INPUTS]
    n = count + 1.0
    y = c + k * n + w0 * u[0] + w1 * u[1] + w2 * u[2]
    step = ca.Function(f"{cls.kind}_step", [count, *u], [n, y, n], ["count", *INPUTS],
                       ["count_next", "y", "n"])
    return NativeLaw(name=cls.kind, step=step,
                     roles={"count": ("state", "count"), **{v: ("input", v) for v in INPUTS}},
                     outputs={"count_next": ("state", "count"), "y": ("output", "y"),
                              "n": ("output", "n")},
                     period=None, initial_state={"count": (0.0,)}, variables=cls.variables)


class CasadiChain(Component):
    """A native chain law stepped as its FMU steps it, by casadi in-process: one call of the
    step Function per base step, the states fed back, the outputs at their starts until the
    first step."""

    def __init__(self, law: NativeLaw):
        self.variables = law.variables
        self.law = law
        super().__init__()

    def initialize(self):
        self._state = {s: np.asarray(x, float) for s, x in self.law.initial_state.items()}
        self._out = {v.name: v.start_value() for v in self.of("output")}

    def do_step(self, t, h):
        f, law = self.law.step, self.law
        for _ in range(round(h / law.period)):
            args = [self._state[target] if role == "state" else self.inputs[target]
                    for role, target in (law.roles[n] for n in f.name_in())]
            res = f(*args)
            res = res if isinstance(res, tuple | list) else [res]
            out = {}
            for name, value in zip(f.name_out(), res, strict=True):
                role, target = law.outputs[name]
                (self._state if role == "state" else out)[target] = np.array(value).ravel()
            self._out = out

    def get_outputs(self):
        return self._out


@dataclass
class System:
    """A random system (module docstring); components are named by their kinds."""

    classes: list[type]
    periods: list[int]
    visible: list[str]
    latency: list[int]
    order: list[int]
    connections: list[tuple[int, str, int, str, int]]  # src, output, dst, input, delay
    groups: list[list[int]] = field(default_factory=list)

    @property
    def names(self) -> list[str]:
        return [c.kind for c in self.classes]

    def after(self, i: int) -> int:
        """Ticks from a chain member's step to its outputs shown (the chain's visible_after)."""
        return self.latency[i] or 1

    def has_latency(self) -> bool:
        return any(self.after(i) > 1 for g in self.groups for i in g)


def random_system(seed: int) -> System:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 6))
    classes = [affine_class(f"a{i}", [float(rng.integers(-8, 9)) / 4, float(rng.integers(1, 4)),
                                      *rng.choice(WEIGHTS, 3)],
                            [float(rng.integers(-4, 5)) / 2 for _ in INPUTS]) for i in range(k)]
    periods = [int(rng.choice([1, 1, 2, 3, 4, 5, 6])) for _ in range(k)]
    visible = [str(rng.choice(["period", "next_tick"])) for _ in range(k)]
    latency = [int(rng.integers(1, 9)) if rng.random() < 0.25 else 0 for _ in range(k)]
    order = [int(i) for i in rng.permutation(k)[:int(rng.integers(0, k + 1))]]
    conns = []
    for dst in range(k):
        for u in INPUTS:
            if rng.random() < 0.75:
                delay = int(rng.integers(1, 5)) if rng.random() < 0.25 else 0
                conns.append((int(rng.integers(k)), str(rng.choice(OUTPUTS)), dst, u, delay))
    s = System(classes, periods, visible, latency, order, conns)
    s.groups = ([order] if order else []) + [
        [i] for i in range(k) if i not in order and (visible[i] == "next_tick" or latency[i])]
    return s


def direct(s: System) -> Master:
    """The system as Duet's master runs it."""
    slots = [Slot(c.kind, c(), p, v, lat) for c, p, v, lat in
             zip(s.classes, s.periods, s.visible, s.latency, strict=True)]
    conns = [Connection(s.names[a], o, s.names[b], i, d) for a, o, b, i, d in s.connections]
    return Master(H0, slots, conns, order=[s.names[i] for i in s.order])


def chained(s: System, make_chain) -> Master:
    """The system as an export makes it (module docstring): chains by ``make_chain(s, group,
    internal)`` and the other components stepped by an outer Jacobi master."""
    where = {i: (s.names[i], "") for i in range(len(s.classes))}
    internal = {id(g): [] for g in s.groups}
    for g in s.groups:
        for i in g:
            where[i] = (chain_kind([s.names[j] for j in g]), f"{s.names[i]}.")
    conns = []
    for a, o, b, i, d in s.connections:
        g = next((g for g in s.groups if a in g and b in g), None)
        if g is not None and d == 0 and a != b:
            internal[id(g)].append((s.names[a], o, s.names[b], i))
        else:
            conns.append(Connection(where[a][0], where[a][1] + o, where[b][0], where[b][1] + i,
                                    d))
    slots = [Slot(c.kind, c(), p) for j, (c, p) in enumerate(zip(s.classes, s.periods,
                                                                 strict=True))
             if not any(j in g for g in s.groups)]
    slots += [Slot(where[g[0]][0], make_chain(s, g, internal[id(g)]), 1) for g in s.groups]
    return Master(H0, slots, conns)


def python_chain(s: System, group, internal) -> Component:
    """The Python chain FMU's component of a group."""
    chain = chain_of(tuple(s.classes[i] for i in group))()
    chain.setup({"base_step": H0, "periods": [s.periods[i] * H0 for i in group],
                 "visible_after": [s.after(i) * H0 for i in group],
                 "connections": ";".join(f"{a}.{o}>{b}.{i}" for a, o, b, i in internal)})
    return chain


def native_law_of(s: System, group, internal) -> NativeLaw:
    return native_chain_law([s.names[i] for i in group], [s.periods[i] * H0 for i in group],
                            H0, internal, [s.after(i) * H0 for i in group],
                            laws=[affine_law(s.classes[i]) for i in group])


def native_chain(s: System, group, internal) -> Component:
    """The native chain's step Function, evaluated by casadi."""
    return CasadiChain(native_law_of(s, group, internal))


def shown(master: Master, s: System, chained_view: bool) -> list[float]:
    """Every output of every component visible at the master's tick."""
    out = []
    for i, name in enumerate(s.names):
        g = next((g for g in s.groups if i in g), None) if chained_view else None
        slot = chain_kind([s.names[j] for j in g]) if g else name
        for o in OUTPUTS:
            out.append(float(master.visible(slot, f"{name}.{o}" if g else o)[0]))
    return out


def trace(master: Master, s: System, chained_view: bool) -> np.ndarray:
    """The visible values at ticks 0 .. TICKS."""
    master.initialize()
    rows = [shown(master, s, chained_view)]
    for _ in range(TICKS):
        master.step_tick()
        rows.append(shown(master, s, chained_view))
    return np.array(rows)


def check(seed: int, native: bool) -> bool:
    """Run system ``seed`` through the steppers and compare; True if the native chain ran."""
    s = random_system(seed)
    want = trace(direct(s), s, False)
    got = trace(chained(s, python_chain), s, True)
    np.testing.assert_array_equal(got, want, err_msg=f"Python chain, system {seed}: {s}")
    if not native or s.has_latency():
        return False
    got = trace(chained(s, native_chain), s, True)
    np.testing.assert_array_equal(got, want, err_msg=f"native chain, system {seed}: {s}")
    return True


def test_1000_random_systems_through_the_python_steppers_the_first_100_the_native_too():
    ran = sum(check(seed, native=seed < NATIVE) for seed in range(SYSTEMS))
    assert ran >= NATIVE // 3  # about half the systems have no latency in a chain


@pytest.mark.slow
def test_the_other_900_systems_through_the_native_chain_too():
    ran = sum(check(seed, native=True) for seed in range(NATIVE, SYSTEMS))
    assert ran >= (SYSTEMS - NATIVE) // 3


def test_a_system_through_the_compiled_native_chains(tmp_path):
    """The first system with three or more members in its order, another chain and no
    latency, through the generated C (native FMUs, FMI 2) instead of casadi."""
    from fmu.importer.adapter import FMUComponent
    from fmu.native import build_native_fmu

    seed, s = next((k, s) for k, s in ((k, random_system(k)) for k in range(SYSTEMS))
                   if len(s.order) >= 3 and len(s.groups) >= 2 and not s.has_latency())

    def compiled(s, group, internal):
        law = native_law_of(s, group, internal)
        comp = FMUComponent(build_native_fmu(law, 2, tmp_path / law.name), law.name)
        comp.setup({})
        return comp

    master = chained(s, compiled)
    try:
        np.testing.assert_array_equal(trace(master, s, True), trace(direct(s), s, False),
                                      err_msg=f"compiled native chain, system {seed}: {s}")
    finally:
        master.terminate()
