"""Parameter rules that numpy and casadi read alike: one table, two checkers.

A :class:`Rule` names a parameter, its size (None: a scalar), the message that refuses it
and ``holds``, an elementwise test written with comparisons, ``abs`` and ``*`` only (``*`` is
"and" on 0/1 values), so that the same lambda runs on a numpy array and on a casadi symbol.
:func:`check` raises the first broken rule of a set of values (the in-process laws and
components); a native FMU compiles ``holds`` of its parameter symbols into its check.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from .finite import DBL_MAX


@dataclass(frozen=True)
class Rule:
    """One parameter's rule: every entry of ``name`` satisfies ``holds`` (module doc)."""

    name: str
    size: int | None
    message: str
    holds: Callable


def finite(v):
    """1 (True) per entry of v that is finite, |v_i| <= DBL_MAX (numpy or casadi)."""
    return abs(v) <= DBL_MAX


def check(rules, values: Mapping) -> None:
    """ValueError "MESSAGE, got VALUE" for the first rule ``values`` break (sizes too)."""
    for r in rules:
        v = values[r.name]
        a = np.asarray(v, dtype=float)
        if (r.size is not None and a.shape != (r.size,)) or not np.all(r.holds(a)):
            raise ValueError(f"{r.message}, got {v}")
