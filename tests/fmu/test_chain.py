"""The chain component (fmu/components/chain.py) against Duet's master's own rules."""

import numpy as np
import pytest

from fmu.components import BUILTIN
from fmu.system.master import Master, Slot

PARAMS = {"t0": 0.05, "lift": 0.0001, "lift_start": 0.0, "speed": [0.4, 0.0, 0.1]}


def _chain(period: float, after: float):
    chain = BUILTIN["chain__reference"]()
    chain.setup({"base_step": 0.001, "periods": period, "visible_after": after,
                 **{f"reference.{k}": v for k, v in PARAMS.items()}})
    return chain


@pytest.mark.parametrize("period, latency", [(5, 0), (5, 3), (4, 9)])
def test_a_chain_stepped_at_the_base_step_shows_outputs_when_the_master_does(period, latency):
    """Duet's master: a 5-tick component with visible = "next_tick" (latency 0 here) or a
    latency L; the chain of it, stepped every tick as a plain Jacobi component, shows the
    same values at every tick (bit for bit)."""
    ref = BUILTIN["reference"]()
    ref.setup(PARAMS)
    duet = Master(0.001, [Slot("r", ref, period, "next_tick", latency)], [])
    chained = Master(0.001, [Slot("c", _chain(period * 1e-3, max(latency, 1) * 1e-3), 1)], [])
    duet.initialize()
    chained.initialize()
    changes, before = [], None
    for n in range(60):
        a, b = duet.visible("r", "p_ref"), chained.visible("c", "reference.p_ref")
        np.testing.assert_array_equal(a, b)
        if before is not None and not np.array_equal(a, before):
            changes.append(n)
        before = a.copy()
        duet.step_tick()
        chained.step_tick()
    # the lift moves p_ref: the value changes at the step ticks plus the visibility delay
    assert len(changes) >= 5
    assert all((n - max(latency, 1)) % period == 0 for n in changes)


def test_a_step_of_several_base_steps_does_them_all_and_off_grid_steps_are_errors():
    one, two = _chain(0.002, 0.001), _chain(0.002, 0.001)
    one.initialize()
    two.initialize()
    for n in range(0, 20, 2):
        one.do_step(n / 1000, 0.001)
        one.do_step((n + 1) / 1000, 0.001)
        two.do_step(n / 1000, 0.002)
        for k, v in one.get_outputs().items():
            np.testing.assert_array_equal(v, two.get_outputs()[k])
    with pytest.raises(ValueError, match="not on the grid"):
        one.do_step(0.0205, 0.001)
    with pytest.raises(ValueError, match="not on the grid"):
        one.do_step(0.021, 0.0015)


def test_chain_parameters_are_checked_with_names():
    chain = BUILTIN["chain__reference"]()
    with pytest.raises(ValueError, match="'mpc.N' names no member"):
        chain.setup({"mpc.N": 3})
    with pytest.raises(ValueError, match=r"periods\[1\] \(reference\) = 0.0015 s"):
        chain.setup({"periods": 0.0015})
    with pytest.raises(ValueError, match="MEMBER.OUTPUT>MEMBER.INPUT"):
        chain.setup({"connections": "reference.p_ref>nobody.x"})
    with pytest.raises(KeyError):
        BUILTIN["chain__reference__nothing"]
    assert "chain__mpc__contact_qp" in BUILTIN and "chain__mpc__mpc" not in BUILTIN
