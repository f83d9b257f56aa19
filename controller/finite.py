"""Finiteness tests, in numpy and as casadi expressions: entry by entry, or by the square.

Two rules, each with its own use:

* **every entry finite** (:func:`entries_finite_sx`): |v_i| <= the largest double, which NaN
  and +-inf fail; a huge finite value passes. The pose check uses it (a position of 1e200
  is a position).
* **the square finite** (:func:`squares_finite`, :func:`squares_finite_sx`): v . v < inf,
  which NaN and inf fail and so does any entry too large to square (|v_i| > ~1.3e154). One
  dot product per vector: what the laws' hot loops check their inputs with, and what the
  compiled QP data checks (a value whose square overflows would overflow the QP too).
"""

from __future__ import annotations

import math

import casadi as ca

#: the largest finite double (sys.float_info.max)
DBL_MAX = 1.7976931348623157e308


def entries_finite_sx(v):
    """1 where every entry of v is finite (|v_i| <= DBL_MAX; NaN and inf fail), else 0."""
    ok = 1
    for i in range(v.numel()):
        ok = ca.logic_and(ok, ca.fabs(v[i]) <= DBL_MAX)
    return ok


def squares_finite_sx(*vectors):
    """1 where v . v < inf for every vector v (NaN, inf and unsquarable entries fail)."""
    ok = 1
    for v in vectors:
        ok = ca.logic_and(ok, ca.dot(v, v) < ca.inf)
    return ok


def squares_finite(*arrays) -> bool:
    """True when a . a is finite for every array a (numpy twin of squares_finite_sx)."""
    return all(math.isfinite(a @ a) for a in arrays)
