"""A chain: several components as one, with the master's timing inside (for export).

Another master (libcosim, OMSimulator) steps every simulator from the values visible before
the step and shows its outputs after it (Jacobi). What Duet's master does beyond that, a
Gauss-Seidel ``order`` (the MPC and the contact QP step one after the other at the same tick,
the second reading the first's fresh output), ``visible = "next_tick"`` and ``latency``, it
cannot be told. A chain carries it: one component, stepped by that master at the base step
h0, that holds the members and does inside what :mod:`orchestrator.master` does.

The kind names the members in their order: ``chain__mpc__contact_qp`` (:func:`chain_kind`).
Variables: every member variable as ``MEMBER.NAME`` (FMI structured names, e.g.
``mpc.f_body[3]``), and the chain's own parameters

* ``base_step`` h0 (s); ``periods`` P_m (s, whole multiples p_m of h0);
* ``visible_after`` V_m (s, whole multiples v_m >= 1 of h0): a member's outputs from its step
  at tick n are outputs of the chain from tick n + v_m on (h0: a Gauss-Seidel member without
  latency, or ``visible = "next_tick"``; its latency L otherwise);
* ``connections``: ``"mpc.f_body>contact_qp.f_body"``, ``;``-separated: member inputs fed by
  member outputs inside the chain (their chain inputs are then ignored).

Semantics, for the doStep over [t_n, t_n + h0] (n = t_n / h0 from integer nanoseconds, as
the master keeps time): the members due at n (n mod p_m = 0) step in the chain's order over
[t_n, t_(n + p_m)]; a member input fed from member s reads s's outputs of this tick if s
stepped before it at n, else the outputs of s visible at n (those of its step at k with
k + v_s <= n; its initial outputs before). The chain's outputs after the step are each
member's latest outputs with k + v_m <= n + 1, i.e. visible from tick n + 1 on to the master,
which is when Duet's master shows them to the other components. A step of h = k h0 does the
ticks n .. n + k - 1 with the inputs held; anything else is an error.
"""

from __future__ import annotations

from collections import deque
from functools import cache

import numpy as np

from ..component import Component, Variable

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


def _ticks(where: str, seconds: float, h0_ns: int, least: int) -> int:
    ns = float(seconds) * 1e9
    k = round(ns / h0_ns)
    if abs(k * h0_ns - ns) > 1.0 or k < least:
        raise ValueError(f"chain: {where} = {float(seconds)!r} s is not a whole multiple "
                         f">= {least} of the base step {h0_ns / 1e9!r} s")
    return k


class ChainComponent(Component):
    """Components stepped together in order, with Duet's master's visibility rules."""

    members: tuple[str, ...] = ()
    default_period = 1e-3

    def __init__(self):
        from . import BUILTIN

        self._comps = {k: BUILTIN[k]() for k in self.members}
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
        self._h0_ns = round(float(self.param("base_step")) * 1e9)
        if self._h0_ns < 1:
            raise ValueError(f"chain: base_step must be >= 1 ns, got {self.param('base_step')}")
        periods = np.atleast_1d(self.param("periods"))
        after = np.atleast_1d(self.param("visible_after"))
        self._p = {k: _ticks(f"periods[{i + 1}] ({k})", periods[i], self._h0_ns, 1)
                   for i, k in enumerate(self.members)}
        self._v = {k: _ticks(f"visible_after[{i + 1}] ({k})", after[i], self._h0_ns, 1)
                   for i, k in enumerate(self.members)}
        self._fed: dict[str, dict[str, tuple[str, str]]] = {k: {} for k in self.members}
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
            self._fed[dm][di] = (sm, so)

    def initialize(self) -> None:
        self._visible, self._pending = {}, {}
        for k, comp in self._comps.items():
            comp.initialize()
            self._visible[k] = self._copy(comp.get_outputs())
            self._pending[k] = deque()

    @staticmethod
    def _copy(outs: dict) -> dict:
        return {n: np.array(v, dtype=float) for n, v in outs.items()}

    def _time(self, n: int) -> float:
        return (n * self._h0_ns) / 1e9

    def do_step(self, t: float, h: float) -> None:
        n0 = round(t * 1e9 / self._h0_ns)
        k = round(h * 1e9 / self._h0_ns)
        if abs(self._time(n0) - t) > 1e-9 or k < 1 or abs(self._time(n0 + k) - t - h) > 1e-9:
            raise ValueError(f"chain: a step from t = {t!r} s of h = {h!r} s is not on the grid "
                             f"of the base step {self._h0_ns / 1e9!r} s")
        for n in range(n0, n0 + k):
            fresh = {}
            for m, comp in self._comps.items():
                p = self._p[m]
                if n % p:
                    continue
                inputs = {}
                for var in comp.of("input"):
                    src = self._fed[m].get(var.name)
                    if src is None:
                        inputs[var.name] = self._inputs[f"{m}.{var.name}"]
                    else:
                        sm, so = src
                        inputs[var.name] = (fresh[sm] if sm in fresh else self._visible[sm])[so]
                comp.set_inputs(inputs)
                tn = self._time(n)
                comp.do_step(tn, self._time(n + p) - tn)
                fresh[m] = self._copy(comp.get_outputs())
                self._pending[m].append((n + self._v[m], fresh[m]))
            for m, q in self._pending.items():
                while q and q[0][0] <= n + 1:
                    self._visible[m] = q.popleft()[1]

    def get_outputs(self) -> dict:
        return {f"{m}.{n}": v for m, outs in self._visible.items() for n, v in outs.items()}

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
    classes = [BUILTIN[k] for k in kinds]  # KeyError for an unknown kind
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
                {"members": tuple(kinds), "kind": chain_kind(kinds), "variables": own + members,
                 "__doc__": doc,
                 "__module__": __name__})
