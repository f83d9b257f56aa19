"""The observer's parameter rules (controller.observer_rules) read alike by the law
(ESOParams), the component and the native FMU's compiled check, and as Table I's ranges
say: beta three finite positive gains, alpha in [0, 1], delta and mass positive, tool_mass
and release_height finite and >= 0."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.observer import ESOParams
from fmu.components.observer import ObserverComponent
from fmu.native.laws import observer_law

#: values on both sides of every rule's edge, and the non-finite ones
VALUES = (-1.0, -1e-9, 0.0, 1e-9, 0.5, 1.0, 1.0 + 1e-9, 3.0, math.inf, -math.inf, math.nan)
value = st.sampled_from(VALUES)
LAW = observer_law()
NAMES = LAW.check.name_in()


def _broken(p: dict) -> list[str]:
    """The rules ``p`` breaks, in the law's order, written out from the ranges above."""
    out = []
    if not all(math.isfinite(b) and b > 0 for b in p["beta"]):
        out.append("observer beta must be three positive gains")
    if not all(0 <= a <= 1 for a in p["alpha"]):
        out.append("observer alpha must be two values in [0, 1]")
    out += [f"observer {n} must be positive" for n in ("delta", "mass") if not p[n] > 0]
    out += [f"observer {n} must be >= 0" for n in ("tool_mass", "release_height")
            if not (math.isfinite(p[n]) and p[n] >= 0)]
    return out


def _native(p: dict) -> str | None:
    """The first message of the native check that refuses ``p`` (None: it passes)."""
    out = LAW.check(**{n: np.asarray(p[n], float) for n in NAMES})
    for k, message in enumerate(LAW.check_messages):
        ok = float(out[f"rule_{k}"])
        if not ok or ok != ok:
            return message
    return None


@settings(max_examples=200, deadline=None)
@given(st.lists(value, min_size=3, max_size=3), st.lists(value, min_size=2, max_size=2),
       value, value, value, value)
def test_law_component_and_native_check_refuse_the_same_parameters(beta, alpha, delta, mass,
                                                                  tool, height):
    p = {"beta": tuple(beta), "alpha": tuple(alpha), "delta": delta, "mass": mass,
         "tool_mass": tool, "release_height": height}
    broken = _broken(p)
    own = [m for m in broken if m.startswith(("observer tool", "observer release"))]
    law = [m for m in broken if m not in own]
    c = ObserverComponent()
    c.setup(p)
    if not broken:
        c.initialize()
        ESOParams(**{k: p[k] for k in ("beta", "alpha", "delta", "mass")})
    else:  # the component checks its own parameters first, then the law's
        with pytest.raises(ValueError, match=re.escape((own + law)[0])):
            c.initialize()
    if law:
        with pytest.raises(ValueError, match=re.escape(law[0])):
            ESOParams(**{k: p[k] for k in ("beta", "alpha", "delta", "mass")})
    if all(math.isfinite(v) for v in [*beta, *alpha, delta, mass, tool, height]):
        # (the FMU refuses a non-finite value when it is set, before its check runs)
        assert _native(p) == (broken[0] if broken else None)


def test_the_period_rule_is_the_law_s():
    with pytest.raises(ValueError, match="observer period must be positive, got 0.0"):
        ESOParams(period=0.0)



DEFAULTS = {"beta": (10.0, 50.0, 100.0), "alpha": (0.5, 0.25), "delta": 0.1, "mass": 0.28,
            "tool_mass": 0.98, "release_height": 0.005}
ONE_BROKEN = [("beta", (10.0, 0.0, 100.0)), ("alpha", (0.5, 1.5)), ("delta", 0.0),
              ("mass", -0.28), ("tool_mass", -1e-9), ("release_height", -0.001)]


def test_the_defaults_pass_everywhere():
    assert _broken(DEFAULTS) == [] and _native(DEFAULTS) is None
    c = ObserverComponent()
    c.setup(DEFAULTS)
    c.initialize()


@pytest.mark.parametrize("name,bad", ONE_BROKEN)
def test_one_broken_rule_is_refused_with_its_message_everywhere(name, bad):
    p = {**DEFAULTS, name: bad}
    [says] = _broken(p)
    assert _native(p) == says
    c = ObserverComponent()
    c.setup(p)
    with pytest.raises(ValueError, match=re.escape(f"{says}, got {bad}")):
        c.initialize()
