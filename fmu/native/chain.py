"""A native chain: the members' NativeLaws composed into one, in Duet's Gauss-Seidel order.

What :mod:`fmu.components.chain` does in Python for the case the controller needs (the
``[simulation] order`` of members without latency), as one casadi step Function stepped at
the base step h0 with an internal tick counter n (a state, 0 at the start):

The timing is :mod:`fmu.system.schedule`'s, the rules Duet's master steps by, composed
symbolically (tests/fmu/test_three_steppers.py holds the three steppers against each other):

* member m (period P_m = p_m h0) is due when n mod p_m = 0 (rule (D), ``is_due`` on the
  symbol n with casadi's ``fmod``); a due member steps once over
  [n h0, (n + p_m) h0] (its time role reads t_(n+p_m) = ((n + p_m) h0_ns) / 1e9, the
  master's doubles: the master hands a member t = t_n and h = t_(n+p_m) - t_n, and
  t_n + h = t_(n+p_m) exactly, for h is exact (Sterbenz: t_n >= t_(n+p_m) / 2 when n >= p_m,
  as at every due tick but 0, where t_n = 0) and so is their sum); a member not due keeps
  its state and holds its outputs (casadi's short-circuit ``if_else``: its step is not
  evaluated);
* a member input fed by a member earlier in the order reads that member's outputs of this
  tick, one fed by a later member its outputs before this tick (what Duet's master shows of
  a Gauss-Seidel member without latency, published at once: ``GS_NOW``);
  a connection from a member to itself is refused;
* the chain's outputs after the step are every member's latest outputs, so the outside sees
  them from the next base tick on, as Duet's master shows a Gauss-Seidel member's outputs.

Jacobi members (``jacobi``, kinds): a member stepped by Duet's master outside the
``[simulation] order`` whose outputs are visible at the next tick (rule (V) with a = 1: a
period of one tick, or ``visible = "next_tick"``; the caller judges that). Its new outputs
are published after the tick (:data:`fmu.system.schedule.JACOBI`): every member reading it
sees its outputs before this tick, wherever the two stand in the order. Placed before the
Gauss-Seidel members, as the master steps them (the Jacobi slots first), such a member reads
theirs before this tick too, so the chain computes what the master does.

A member without a period and without states (a function of the time, its parameters and its
inputs: the reference) shows, before its first step, its value at the chain's start (tick 0,
time 0), as its own FMU does from exitInitializationMode on and Duet's component from
``initialize`` on: a member reading it at tick 0 gets that value, not the declared starts.

Variables are named as the Python chain FMU names them (``KIND.NAME``, same units, starts
and descriptions), so an exported system connects to either the same way; the chain's own
settings (base step, periods, connections) are baked into the law, not parameters. A member
period given by a parameter (the MPC's ``ts``) must equal the member's period in the chain
(a check rule). A member's input guards are the chain's, their messages prefixed with the
member's kind, showing the chain's ``KIND.NAME`` input (no values when a member feeds it);
a member not due refuses nothing. Refused (ValueError): a latency (outputs visible later
than the next base tick; ``visible = "next_tick"`` is the next base tick, as here), a
member kind without a native law, a period that is no whole multiple of h0, a connection
naming no output of its source or no input of its target.
"""

from __future__ import annotations

import re

import casadi as ca
import numpy as np

from fmu.component import Variable
from fmu.components.chain import chain_kind
from fmu.system.schedule import GS_NOW, JACOBI, is_due, member_latency, publishing
from fmu.system.ticks import ticks_of

from .catalog import LAWS, native_law
from .spec import NativeLaw

#: tolerance on a member's period parameter against its period in the chain, s
PERIOD_TOL = 1e-9


def _c(text: str) -> str:
    """A casadi-side name for ``text`` (a C identifier)."""
    return re.sub(r"\W", "_", text)


def member_laws(kinds) -> list[NativeLaw]:
    """The native law of each member kind (ValueError naming those without one)."""
    missing = [k for k in kinds if k not in LAWS]
    if missing:
        raise ValueError(f"native chain: no native law of {', '.join(missing)} (native laws: "
                         f"{', '.join(LAWS)})")
    return [native_law(k) for k in kinds]


def _prefixed(kind: str, v: Variable) -> Variable:
    return Variable(f"{kind}.{v.name}", v.causality, v.size, v.unit, f"{kind}: {v.description}",
                    start=v.start, type=v.type, units=v.units, tunable=v.tunable)


class _Builder:
    """The symbols, states and wiring of a native chain while it is composed."""

    def __init__(self, h0: float):
        self.h0 = h0
        self.n = ca.MX.sym("n")
        self.inputs = {"n": self.n}  # casadi name -> symbol
        self.roles = {"n": ("state", "n")}
        self.outputs: dict[str, tuple[str, str]] = {"n_next": ("state", "n")}
        self.results: list[ca.MX] = [self.n + 1]
        self.out_names = ["n_next"]
        self.initial = {"n": (0.0,)}
        self.variables: list[Variable] = []
        self.choices: dict[str, tuple] = {}
        #: kind -> its outputs visible now: those before the tick (the chain's states) until
        #: it steps, then its new ones (a Gauss-Seidel member without latency, published at
        #: once: :data:`fmu.system.schedule.GS_NOW`)
        self.visible: dict[str, dict[str, ca.MX]] = {}
        self.guards: list[tuple[str, str]] = []  # the members' guards, as the chain's
        self.guard_flags: list[ca.MX] = []

    def symbol(self, name: str, size: int, role: tuple[str, str]) -> ca.MX:
        """A new input of the chain's step."""
        key = _c(name)
        if key in self.inputs:
            raise ValueError(f"native chain: two inputs of its step are named {key!r}")
        self.inputs[key] = ca.MX.sym(key, size)
        self.roles[key] = role
        return self.inputs[key]

    def result(self, name: str, expr: ca.MX, target: tuple[str, str]) -> None:
        """A new output of the chain's step."""
        key = _c(name) + "_next"
        if key in self.outputs:
            raise ValueError(f"native chain: two outputs of its step are named {key!r}")
        self.results.append(expr)
        self.out_names.append(key)
        self.outputs[key] = target


def _declare(b: _Builder, kind: str, law: NativeLaw) -> dict[str, ca.MX]:
    """The member's variables in the chain; symbols of its inputs and parameters (by name),
    held outputs (``out:NAME``, chain state ``KIND.out.NAME``) and states (``state:S``,
    chain state ``KIND.x.S``)."""
    syms = {}
    for v in law.variables:
        b.variables.append(_prefixed(kind, v))
        if v.name in law.choices:
            b.choices[f"{kind}.{v.name}"] = law.choices[v.name]
        if v.causality in ("input", "parameter"):
            syms[v.name] = b.symbol(f"{kind}.{v.name}", v.size, (v.causality, f"{kind}.{v.name}"))
        elif v.causality == "output":
            state = f"{kind}.out.{v.name}"
            b.initial[state] = tuple(float(x) for x in v.start_value())
            syms[f"out:{v.name}"] = b.symbol(state, v.size, ("state", state))
            b.visible.setdefault(kind, {})[v.name] = syms[f"out:{v.name}"]
    for s, x0 in law.initial_state.items():
        b.initial[f"{kind}.x.{s}"] = tuple(float(x) for x in np.ravel(x0))
        syms[f"state:{s}"] = b.symbol(f"{kind}.x.{s}", law.state_sizes()[s],
                                      ("state", f"{kind}.x.{s}"))
    return syms


def _arguments(b: _Builder, kind: str, law: NativeLaw, syms: dict, fed: dict,
               p: int) -> dict[str, ca.MX]:
    """What feeds each input of the member's step in the chain."""
    args = {}
    for name, (role, target) in law.roles.items():
        if role == "state":
            args[name] = syms[f"state:{target}"]
        elif role == "time":
            args[name] = _time_at_end(b, p)
        elif role == "input" and target in fed:
            src, out = fed[target]  # this tick's outputs if src stepped before, else held
            args[name] = b.visible[src][out]
        else:
            args[name] = syms[target]
    return args


def _time_at_end(b: _Builder, p: int) -> ca.MX:
    """t_(n+p) = ((n + p) h0_ns) / 1e9: the end t + h of a step of p ticks from tick n, as
    Duet's master computes it from integer nanoseconds (module docstring)."""
    return ((b.n + p) * float(round(b.h0 * 1e9))) / 1e9


def _targets(kind: str, law: NativeLaw) -> list[tuple[str, str]]:
    """(step output, what it updates: ``state:S`` or ``out:NAME``) of the member."""
    return [(n, f"{role}:{t}" if role == "state" else f"out:{t}")
            for n, (role, t) in law.outputs.items() if role != "guard"]


def _guard_output(law: NativeLaw) -> str | None:
    """The step output holding the member's input guards, if it has guards."""
    return next((n for n, (role, _t) in law.outputs.items() if role == "guard"), None)


def _member_step(b: _Builder, kind: str, law: NativeLaw, syms: dict, fed: dict,
                 p: int, published: int = GS_NOW) -> None:
    """Compose member ``kind`` into the chain: due, it steps; not due, it holds; its new
    outputs visible at once (GS_NOW) or after the tick (JACOBI)."""
    args = _arguments(b, kind, law, syms, fed, p)
    targets = _targets(kind, law)
    held = [syms[t] for _, t in targets]
    outs = [n for n, _ in targets]
    guard = _guard_output(law)
    if guard is not None:  # a member not due refuses nothing
        outs.append(guard)
        held.append(ca.MX(ca.DM.zeros(len(law.guards))))
    new = _switch(kind, law, args, outs, held, is_due(b.n, p, ca.fmod))
    if guard is not None:
        b.guard_flags.append(new.pop())
        for message, name in law.guards:  # shown when the chain has it as an input
            shown = name and name not in fed and f"{kind}.{name}"
            b.guards.append((f"{kind}: {message}", shown or ""))
    for (_, t), expr in zip(targets, new, strict=True):
        what, _, name = t.partition(":")
        if what == "out":
            if published == GS_NOW:
                b.visible[kind][name] = expr
            b.result(f"{kind}.out.{name}", expr, ("state", f"{kind}.out.{name}"))
            b.result(f"{kind}.{name}", expr, ("output", f"{kind}.{name}"))
        else:
            b.result(f"{kind}.x.{name}", expr, ("state", f"{kind}.x.{name}"))


def _shown_at_start(b: _Builder, kind: str, law: NativeLaw, syms: dict, fed: dict) -> None:
    """A member without a period and without states: at tick 0 its outputs seen before it
    steps are its step at time 0 (the module docstring), evaluated only then."""
    if law.period is not None or law.initial_state:
        return
    args = _arguments(b, kind, law, syms, fed, 0)  # its time t_n: 0 when it is used
    targets = _targets(kind, law)
    held = [syms[t] for _, t in targets]
    start = _switch(f"{kind}_start", law, args, [n for n, _ in targets], held, b.n == 0)
    for (_, t), expr in zip(targets, start, strict=True):
        b.visible[kind][t.partition(":")[2]] = expr


def _switch(kind: str, law: NativeLaw, args: dict, outs: list[str], held: list,
            due) -> list[ca.MX]:
    """Short-circuit: the member's step when due, else the held values (not evaluated)."""
    f = law.step
    names = list(args)
    local = [ca.MX.sym(_c(n), f.sparsity_in(n)) for n in names]
    actual = [ca.reshape(args[n], f.sparsity_in(n).size1(), f.sparsity_in(n).size2())
              for n in names]
    extra = [ca.MX.sym(f"held{i}", h.sparsity()) for i, h in enumerate(held)]
    res = f.call(dict(zip(names, local, strict=True)))
    step = ca.Function(f"{kind}_step", local + extra, [ca.vec(res[n]) for n in outs])
    keep = ca.Function(f"{kind}_keep", local + extra, extra)
    sw = ca.Function.if_else(f"{kind}_if_due", step, keep)
    return sw.call([due, *actual, *held])


def _check(b: _Builder, kinds, laws, periods) -> tuple[ca.Function | None, tuple[str, ...]]:
    """The members' check rules on the chain's parameters, and their period rules."""
    params = {v.name: b.inputs[_c(v.name)] for v in b.variables if v.causality == "parameter"}
    rules, messages = [], []
    for kind, law, P in zip(kinds, laws, periods, strict=True):
        if law.check is not None:
            res = law.check.call({n: params[f"{kind}.{n}"] for n in law.check.name_in()})
            rules += [res[n] for n in law.check.name_out()]
            messages += law.check_messages
        if isinstance(law.period, str):
            rules.append(ca.fabs(params[f"{kind}.{law.period}"] - P) <= PERIOD_TOL)
            messages.append(f"{kind}.{law.period} must be {P!r} s, its period in the chain")
    if not rules:
        return None, ()
    names = list(params)
    f = ca.Function("chain_native_check", [params[n] for n in names], rules, names,
                    [f"rule{i}" for i in range(len(rules))])
    return f, tuple(messages)


def _check_fixed_periods(kinds, laws, periods) -> None:
    for kind, law, P in zip(kinds, laws, periods, strict=True):
        if isinstance(law.period, (int, float)) and abs(float(law.period) - P) > PERIOD_TOL:
            raise ValueError(f"native chain: {kind} has the fixed period {law.period!r} s, "
                             f"the chain gives it {P!r} s")


def _feeds(kinds, laws, connections) -> dict[str, dict[str, tuple[str, str]]]:
    fed = {k: {} for k in kinds}
    law_of = dict(zip(kinds, laws, strict=True))
    for src, out, dst, inp in connections:
        where = f"native chain: connection {src}.{out} -> {dst}.{inp}"
        if src not in fed or dst not in fed:
            raise ValueError(f"{where} names a kind that is not a member ({', '.join(kinds)})")
        if src == dst:
            raise ValueError(f"native chain: {dst}.{inp} is fed by its own member")
        for kind, name, causality in ((src, out, "output"), (dst, inp, "input")):
            names = [v.name for v in law_of[kind].variables if v.causality == causality]
            if name not in names:
                raise ValueError(f"{where}: {kind} has no {causality} {name!r} "
                                 f"({', '.join(names)})")
        fed[dst][inp] = (src, out)
    return fed


def _refuse_latencies(kinds, visible_after, h0: float) -> None:
    """Every member published as a Gauss-Seidel member without latency (rule (V) of
    :mod:`fmu.system.schedule`: visible from the next base tick), the one case composed."""
    for kind, after in zip(kinds, visible_after or (), strict=False):
        a = ticks_of(after, h0, f"native chain: visible_after of {kind}")
        if publishing(True, member_latency(a)) != GS_NOW:
            raise ValueError("native chain: a member's latency (outputs visible later than "
                             "the next base tick) is not supported")


def native_chain_law(kinds, periods, base_step: float, connections=(),
                     visible_after=None, laws=None, jacobi=()) -> NativeLaw:
    """The native chain of member ``kinds`` (in order) with their ``periods`` (s), stepped at
    ``base_step``; ``connections`` (src kind, output, dst kind, input) feed members inside;
    ``laws``: the members' NativeLaws, in order (default: the catalog's of each kind);
    ``jacobi``: the member kinds published after the tick (module docstring)."""
    kinds, h0 = list(kinds), float(base_step)
    if len(set(kinds)) != len(kinds) or not kinds:
        raise ValueError(f"native chain: each member kind once, got {kinds}")
    stray = [k for k in jacobi if k not in kinds]
    if stray:
        raise ValueError(f"native chain: Jacobi member {', '.join(stray)} is not a member "
                         f"({', '.join(kinds)})")
    _refuse_latencies(kinds, visible_after, h0)
    laws = member_laws(kinds) if laws is None else list(laws)
    periods = [float(P) for P in periods]
    _check_fixed_periods(kinds, laws, periods)
    ticks = [ticks_of(P, h0, f"native chain: period of {k}")
             for k, P in zip(kinds, periods, strict=True)]
    fed = _feeds(kinds, laws, connections)
    b = _Builder(h0)
    syms = {kind: _declare(b, kind, law) for kind, law in zip(kinds, laws, strict=True)}
    for kind, law in zip(kinds, laws, strict=True):
        _shown_at_start(b, kind, law, syms[kind], fed[kind])
    for kind, law, p in zip(kinds, laws, ticks, strict=True):
        _member_step(b, kind, law, syms[kind], fed[kind], p,
                     JACOBI if kind in jacobi else GS_NOW)
    if b.guards:
        b.results.append(ca.vertcat(*b.guard_flags))
        b.out_names.append("guards")
        b.outputs["guards"] = ("guard", "guards")
    name = chain_kind(kinds)
    names = list(b.inputs)
    step = ca.Function(f"native_chain_{'_'.join(kinds)}", [b.inputs[n] for n in names],
                       b.results, names, b.out_names)
    check, messages = _check(b, kinds, laws, periods)
    return NativeLaw(name=name, step=step, roles=b.roles, outputs=b.outputs, period=h0,
                     initial_state=b.initial, variables=tuple(b.variables), choices=b.choices,
                     description=f"Duet's {', '.join(kinds)} stepped in this order at the "
                                 f"base step {h0!r} s (a native chain)",
                     check=check, check_messages=messages, guards=tuple(b.guards))
