"""Due-slot tables: which slot steps at which tick, and from which tick its outputs are seen.

The rules the master, the Python chain and the native chain share (:mod:`fmu.system.master`
states them in full). A slot of period p ticks is due at tick n when

    n mod p = 0                                                          (D)

and the outputs of its step at n are visible from tick n + a, with

    a = L  if it has a latency L >= 1,  else 1 if visible = "next_tick",  else p.    (V)

A Gauss-Seidel member is published at once instead: without a latency its outputs are
visible at n itself (to the members after it in the order; every other slot has read tick
n's values already, so it sees them from n + 1), with one they are handed to the members
after it at n and visible to everyone at n + L.

Rule (D) repeats every C = lcm(p_1, ..., p_k) ticks, so a table of C rows (row r: the slots
due at the ticks n with n mod C = r, in stepping order) answers "who is due at n" with one
look-up; periods whose C exceeds ``MAX_CYCLE`` are not tabled.
"""

from __future__ import annotations

import math
import operator

MAX_CYCLE = 10_000  # ticks: the longest cycle tabled
#: how a slot's outputs are published: after a (Jacobi), at once (Gauss-Seidel without a
#: latency), to the later members at once and to all after L (Gauss-Seidel with a latency)
JACOBI, GS_NOW, GS_LATE = 0, 1, 2


def is_due(n, period, mod=operator.mod):
    """Rule (D): n mod p = 0; ``n`` an int, or a casadi symbol with ``mod=casadi.fmod``."""
    return mod(n, period) == 0


def shown_after(period: int, visible: str, latency: int) -> int:
    """Rule (V): the ticks a from a slot's step to the tick its outputs become visible."""
    if latency > 0:
        return latency
    return 1 if visible == "next_tick" else period


def publishing(gauss_seidel: bool, latency: int) -> int:
    """How a slot's outputs are published (module docstring): JACOBI, GS_NOW or GS_LATE."""
    if not gauss_seidel:
        return JACOBI
    return GS_LATE if latency > 0 else GS_NOW


def member_latency(after: int) -> int:
    """The latency of a Gauss-Seidel member whose outputs are visible ``after`` ticks after
    its step (a chain's ``visible_after``): none for the next tick, as (V) publishes it."""
    return after if after > 1 else 0


def cycle_of(periods) -> int:
    """C = lcm of the periods (1 for none): the ticks after which rule (D) repeats."""
    return math.lcm(*periods) if periods else 1


def due_at(periods, n: int) -> list[int]:
    """The indices of the slots due at tick n by rule (D), in the order given."""
    return [i for i, p in enumerate(periods) if is_due(n, p)]


def due_table(periods, max_cycle: int = MAX_CYCLE) -> list[list[int]] | None:
    """Row r = :func:`due_at` (periods, r) for r = 0 .. C - 1 (C = :func:`cycle_of`), so the
    slots due at n are row n mod C; None when C > ``max_cycle``."""
    periods = list(periods)
    cycle = cycle_of(periods)
    if cycle > max_cycle:
        return None
    return [due_at(periods, r) for r in range(cycle)]
