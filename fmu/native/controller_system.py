"""What a controller FMU holds: a mode's components other than the plant, their periods and
wiring, read from the mode's tables (the TOML of ``configs/modes``, or a run configuration's).

A :class:`System` is the members (component name, kind, period), the connections of the mode
(source, output, target, input: component names) and the Gauss-Seidel ``[simulation] order``.
Duet's master steps the members not in the order first, in their declaration order, by the
Jacobi rule, then those of the order one after the other (:mod:`fmu.system.master`);
:func:`stepping` gives that order, the one the native chain is composed in.

Refused (ValueError naming it): a member given without a kind, a latency (the native chain
has none), a Jacobi member whose outputs the master shows later than the next tick (rule (V)
of :mod:`fmu.system.schedule` with a > 1, e.g. a 100 ms member outside the order), a
connection delay, an order naming a component that is not a member.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from fmu.system.schedule import shown_after
from fmu.system.ticks import ticks_of

_ROOT = Path(__file__).resolve().parents[2]
#: the proposed controller's mode (the transport paper's MPC + NESO + admittance)
MODE = _ROOT / "configs" / "modes" / "mpc_neso_ac.toml"
#: the component the controller is connected to (its inputs are that component's outputs)
OUTSIDE = "plant"
#: the base step when the tables name none, s (experiment A's)
BASE_STEP = 1e-3


class Member(NamedTuple):
    """A component of the controller: its name in the mode, kind and period (s)."""

    name: str
    kind: str
    period: float


@dataclass(frozen=True)
class System:
    """The controller's members (declaration order), connections, order and base step."""

    members: tuple[Member, ...]
    connections: tuple[tuple[str, str, str, str], ...]
    order: tuple[str, ...]
    base_step: float
    outside: str = OUTSIDE
    source: str = ""

    def member(self, name: str) -> Member:
        """The member called ``name``."""
        return next(m for m in self.members if m.name == name)

    def kind_of(self, name: str) -> str:
        """The kind of component ``name`` (the outside's name for the outside)."""
        return name if name == self.outside else self.member(name).kind


def mode_tables(path: Path = MODE) -> dict:
    """The tables of a mode's TOML file."""
    with open(path, "rb") as f:
        return tomllib.load(f)


def _members(tables: dict, outside: str, base: float, where: str) -> tuple[Member, ...]:
    order = set((tables.get("simulation") or {}).get("order") or ())
    members = []
    for name, comp in tables.get("components", {}).items():
        if name == outside:
            continue
        if "kind" not in comp:
            raise ValueError(f"{where}: component {name} has no kind (a native controller "
                             "is made of component kinds, not FMU files)")
        if comp.get("latency"):
            raise ValueError(f"{where}: component {name} has a latency (the native chain "
                             "has none)")
        period = float(comp["period"])
        p = ticks_of(period, base, f"{where}: period of {name}")
        if name not in order and shown_after(p, comp.get("visible", "period"), 0) != 1:
            raise ValueError(f"{where}: component {name} (period {period!r} s, outside the "
                             "order) shows its outputs later than the next tick; the native "
                             "chain publishes a Jacobi member's at the next tick")
        members.append(Member(name, comp["kind"], period))
    return tuple(members)


def _connections(tables: dict, names: set, where: str) -> tuple[tuple[str, str, str, str], ...]:
    out = []
    for c in tables.get("connections", []):
        if c.get("delay"):
            raise ValueError(f"{where}: connection {c['from']} -> {c['to']} has a delay (the "
                             "native chain has none)")
        (s, o), (t, i) = c["from"].split(".", 1), c["to"].split(".", 1)
        if s in names or t in names:
            out.append((s, o, t, i))
    return tuple(out)


def system_of(tables: dict, outside: str = OUTSIDE, source: str = "") -> System:
    """The controller of a mode's (or run configuration's) ``tables``: every component but
    ``outside`` (module docstring)."""
    where = source or "controller"
    sim = tables.get("simulation") or {}
    base = float(sim.get("base_step", BASE_STEP))
    order = tuple(sim.get("order") or ())
    names = set(tables.get("components", {})) - {outside}
    stray = [n for n in order if n not in names]
    if stray:
        raise ValueError(f"{where}: [simulation] order names {', '.join(stray)}, not a member "
                         f"of the controller ({', '.join(sorted(names))})")
    members = _members(tables, outside, base, where)
    return System(members, _connections(tables, names, where), order, base,
                  outside, where)


def stepping(system: System) -> list[Member]:
    """The members as Duet's master steps them in a tick: the Jacobi ones (outside the
    order) in declaration order, then the order's."""
    gs = set(system.order)
    return ([m for m in system.members if m.name not in gs]
            + [system.member(n) for n in system.order])
