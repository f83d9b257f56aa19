"""Every parameter range a component declares (Variable.bounds, what ``duet describe``
shows) is the component's own: its default lies inside, and a value just outside each
finite end is refused at set-up with a message naming the parameter."""

import math

import pytest

from fmu.components import BUILTIN

KINDS = [k for k in BUILTIN if k != "plant"]  # the plant declares none (and builds DART)
BOUNDED = [(k, v) for k in KINDS for v in BUILTIN[k].variables
           if v.causality == "parameter" and v.bounds]


def _outside(bounds):
    """Values just outside each finite end of the interval."""
    lo, hi, lo_closed, hi_closed = bounds
    out = []
    if math.isfinite(lo):
        out.append(lo - 1e-6 * max(1.0, abs(lo)) if lo_closed else lo)
    if math.isfinite(hi):
        out.append(hi + 1e-6 * max(1.0, abs(hi)) if hi_closed else hi)
    return out


def _inside(value, bounds):
    lo, hi, lo_closed, hi_closed = bounds
    return ((lo <= value if lo_closed else lo < value)
            and (value <= hi if hi_closed else value < hi))


def test_the_main_kinds_declare_ranges():
    assert {k for k, _ in BOUNDED} >= {"observer", "admittance", "contact_qp", "grip", "mpc",
                                       "reference"}


@pytest.mark.parametrize("kind,var", BOUNDED, ids=[f"{k}.{v.name}" for k, v in BOUNDED])
def test_a_declared_range_is_what_the_component_accepts(kind, var):
    default = var.default()
    for x in (default if isinstance(default, tuple) else (default,)):
        assert _inside(x, var.bounds), (kind, var.name, x)
    for bad in _outside(var.bounds):
        value = [bad] * var.size if var.size > 1 else bad
        c = BUILTIN[kind]()
        with pytest.raises(ValueError, match=var.name):
            c.setup({var.name: value})
            c.initialize()
