"""A chain: several components as one, with the master's timing inside (for export).

Another master (libcosim, OMSimulator) steps every simulator from the values visible before
the step and shows its outputs after it (Jacobi). What Duet's master does beyond that, a
Gauss-Seidel ``order`` (the MPC and the contact QP step one after the other at the same tick,
the second reading the first's fresh output), ``visible = "next_tick"`` and ``latency``, it
cannot be told. A chain carries it: one component, stepped by that master at the base step
h0, that holds the members and steps them with Duet's master (:mod:`fmu.system.master`)
inside: the members in the chain's order as its Gauss-Seidel order, each with the latency
v_m (none for v_m = 1, :func:`fmu.system.schedule.member_latency`), behind a source that
shows the chain's inputs.

The kind names the members in their order: ``chain__mpc__contact_qp`` (:func:`chain_kind`).
Variables: every member variable as ``MEMBER.NAME`` (FMI structured names, e.g.
``mpc.f_body[3]``), and the chain's own parameters

* ``base_step`` h0 (s); ``periods`` P_m (s, whole multiples p_m of h0);
* ``visible_after`` V_m (s, whole multiples v_m >= 1 of h0): a member's outputs from its step
  at tick n are outputs of the chain from tick n + v_m on (h0: a Gauss-Seidel member without
  latency, or ``visible = "next_tick"``; its latency L otherwise);
* ``connections``: ``"mpc.f_body>contact_qp.f_body"``, ``;``-separated: member inputs fed by
  member outputs inside the chain (their chain inputs are then ignored).

Semantics, for the doStep over [t_n, t_n + h0] (n = t_n / h0 in whole ticks,
:mod:`fmu.system.ticks`; the members' times from integer nanoseconds, as the master keeps
time): the members due at n (n mod p_m = 0) step in the chain's order over
[t_n, t_(n + p_m)]; a member input fed from member s reads s's outputs of this tick if s
stepped before it at n, else the outputs of s visible at n (those of its step at k with
k + v_s <= n; its initial outputs before). The chain's outputs after the step are each
member's latest outputs with k + v_m <= n + 1, i.e. visible from tick n + 1 on to the master,
which is when Duet's master shows them to the other components. A step of h = k h0 does the
ticks n .. n + k - 1 with the inputs held; anything else is an error, as is a step that
does not start where the last one ended (the first may start at any tick: the start time).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..component import Component, Variable
from ..system.master import ComponentError, Connection, Master, Slot
from ..system.schedule import member_latency
from ..system.ticks import whole_ticks

PREFIX = "chain"
SEP = "__"
OWN = ("base_step", "periods", "visible_after", "connections")


def chain_kind(kinds) -> str:
    """The kind of the chain of these member kinds, in order."""
    return SEP.join((PREFIX, *kinds))


def member_kinds(kind: str) -> tuple[str, ...] | None:
    """The member kinds a chain kind names (None for a kind that is not a chain)."""
    parts = kind.split(SEP)
    if parts[0] != PREFIX or len(parts) < 2:
        return None
    return tuple(parts[1:])


#: the inner master's slot that shows the chain's inputs (no member kind has a space)
INPUTS = "chain inputs"


def _whole(where: str, seconds: float, base: float) -> int:
    """A chain parameter as a whole number >= 1 of base steps (:mod:`fmu.system.ticks`)."""
    k = whole_ticks(seconds, base)
    if k is None:
        raise ValueError(f"chain: {where} = {float(seconds)!r} s is not a whole multiple "
                         f">= 1 of the base step {base!r} s")
    return k


def _unwrapped(call) -> None:
    """``call()``, a member's failure raised as the member raised it (the inner master
    wraps it in a ComponentError; the chain's host names the chain)."""
    try:
        call()
    except ComponentError as exc:
        if exc.__cause__ is None:
            raise
        cause = exc.__cause__
    else:
        return
    raise cause


class _Inputs(Component):
    """The chain's inputs that no member feeds, as outputs of a source stepped first at each
    tick (its outputs are the chain's live input values)."""

    kind = INPUTS

    def __init__(self, chain: Component, variables: list[Variable]):
        self.variables = tuple(variables)
        self._chain = chain
        super().__init__()

    def initialize(self) -> None:
        pass

    def do_step(self, t: float, h: float) -> None:
        pass

    def get_outputs(self) -> dict:
        return self._chain.inputs


class ChainComponent(Component):
    """Components stepped together in order, with Duet's master's visibility rules."""

    members: tuple[str, ...] = ()
    #: the class of each member, in order
    member_classes: tuple[type, ...] = ()
    default_period = 1e-3

    def __init__(self):
        self._comps = {k: c() for k, c in zip(self.members, self.member_classes, strict=True)}
        super().__init__()

    def accepts_any_parameter(self) -> bool:
        return True

    def setup(self, parameters: dict | None = None) -> None:
        params = dict(parameters or {})
        per = {k: {} for k in self.members}
        for name, v in params.items():
            if name in OWN:
                continue
            m, _, sub = name.partition(".")
            if m not in per or not sub:
                raise ValueError(f"chain: parameter {name!r} names no member; members are "
                                 f"{', '.join(self.members)}, own parameters "
                                 f"{', '.join(OWN)}")
            per[m][sub] = v
        self.parameters = params
        for k, comp in self._comps.items():
            comp.setup(per[k])
        h0 = float(self.param("base_step"))
        if round(h0 * 1e9) < 1:
            raise ValueError(f"chain: base_step must be >= 1 ns, got {self.param('base_step')}")
        periods = np.atleast_1d(self.param("periods"))
        after = np.atleast_1d(self.param("visible_after"))
        slots = [Slot(k, comp, _whole(f"periods[{i + 1}] ({k})", periods[i], h0),
                      latency=member_latency(_whole(f"visible_after[{i + 1}] ({k})", after[i],
                                                    h0)))
                 for i, (k, comp) in enumerate(self._comps.items())]
        fed: dict[str, dict[str, tuple[str, str]]] = {k: {} for k in self.members}
        for item in filter(None, (s.strip() for s in str(self.param("connections")).split(";"))):
            src, arrow, dst = item.partition(">")
            (sm, _, so), (dm, _, di) = src.strip().partition("."), dst.strip().partition(".")
            if not arrow or sm not in self._comps or dm not in self._comps:
                raise ValueError(f"chain: connection {item!r} must be MEMBER.OUTPUT>MEMBER."
                                 f"INPUT with members {', '.join(self.members)}")
            vo, vi = self._comps[sm].variable(so), self._comps[dm].variable(di)
            if vo.causality != "output" or vi.causality != "input" or vo.size != vi.size:
                raise ValueError(f"chain: connection {item!r} must join an output to an "
                                 "input of the same size")
            fed[dm][di] = (sm, so)
        self._master = self._inner_master(h0, slots, fed)

    def _inner_master(self, h0: float, slots: list[Slot], fed: dict) -> Master:
        """Duet's master of the members in the chain's order (Gauss-Seidel), each input fed
        by a member or else by the chain's input of its name (the source ``INPUTS``)."""
        shown, conns = [], []
        for k, comp in self._comps.items():
            for var in comp.of("input"):
                src = fed[k].get(var.name)
                if src is None:
                    shown.append(Variable(f"{k}.{var.name}", "output", var.size))
                    src = (INPUTS, f"{k}.{var.name}")
                conns.append(Connection(*src, k, var.name))
        inputs = Slot(INPUTS, _Inputs(self, shown), 1)
        try:
            return Master(h0, [inputs, *slots], conns, order=[INPUTS, *self.members],
                          time_steps=False)
        except ValueError as exc:
            raise ValueError(f"chain: {exc}") from None

    def initialize(self) -> None:
        _unwrapped(self._master.initialize)
        self._stepped = False

    def do_step(self, t: float, h: float) -> None:
        m = self._master
        n0, k = whole_ticks(t, m.h0, least=0), whole_ticks(h, m.h0)
        if n0 is None or k is None:
            raise ValueError(f"chain: a step from t = {t!r} s of h = {h!r} s is not on the grid "
                             f"of the base step {m.h0!r} s")
        if n0 != m.tick:
            if self._stepped:
                raise ValueError(f"chain: a step from t = {t!r} s does not start where the "
                                 f"last one ended (t = {m.time_of(m.tick)!r} s)")
            m.tick = n0  # the first step: the experiment's start time
        self._stepped = True
        for _ in range(k):
            _unwrapped(m.step_tick)

    def get_outputs(self) -> dict:
        m = self._master
        return {f"{k}.{n}": v for k in self.members for n, v in m.outputs(k).items()}

    def apply_tuning(self, changes: dict) -> None:
        per: dict[str, dict] = {}
        for name, v in changes.items():
            m, _, sub = name.partition(".")
            per.setdefault(m, {})[sub] = v
        for m, ch in per.items():
            self._comps[m].tune(ch)

    def terminate(self) -> None:
        for comp in self._comps.values():
            comp.terminate()


@cache
def chain_class(kinds: tuple[str, ...]) -> type:
    """The chain component class of these member kinds (KeyError for an unknown one)."""
    from . import BUILTIN

    if not kinds or len(set(kinds)) != len(kinds):
        raise KeyError(chain_kind(kinds))
    return chain_of(tuple(BUILTIN[k] for k in kinds))  # KeyError for an unknown kind


def chain_of(classes: tuple[type, ...]) -> type:
    """The chain component class of these component classes, in order (their ``kind``s
    name the members: each once)."""
    kinds = tuple(c.kind for c in classes)
    if not kinds or len(set(kinds)) != len(kinds):
        raise ValueError(f"chain: each member kind once, got {kinds}")
    n = len(kinds)
    own = (
        Variable("base_step", "parameter", 1, "s", "base step of the master that steps the "
                 "chain (its communication step)", start=1e-3),
        Variable("periods", "parameter", n, "s", "period of each member, in the chain's "
                 "order", start=tuple(float(c.default_period) for c in classes)),
        Variable("visible_after", "parameter", n, "s", "time after a member's step at which "
                 "its outputs become the chain's outputs", start=(1e-3,) * n),
        Variable("connections", "parameter", 1, "1", "member inputs fed inside the chain: "
                 "'m.out>k.in' joined by ';'", start="", type="string"),
    )
    members = tuple(
        Variable(f"{k}.{v.name}", v.causality, v.size, v.unit, f"{k}: {v.description}",
                 start=v.start, type=v.type, units=v.units, tunable=v.tunable)
        for k, c in zip(kinds, classes, strict=True) for v in c.variables)
    doc = (f"Duet components {', '.join(kinds)} stepped in this order at the base step, with "
           "Duet's master's visibility rules (a chain).\n\n" + (ChainComponent.__doc__ or ""))
    return type(chain_kind(kinds), (ChainComponent,),
                {"members": kinds, "member_classes": tuple(classes), "kind": chain_kind(kinds),
                 "variables": own + members, "__doc__": doc, "__module__": __name__})
