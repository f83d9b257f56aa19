"""The grip reflex's law (controller.grip, eq. G0-G4) against its closed forms."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.grip import GripParams, grip_step_function

F = grip_step_function()
P = GripParams()
MU, RHO, DT = P.mu, P.rho_on, P.period


def _qp(normal):
    """A desired reading with this normal force on the pad (reading sign: -n along z)."""
    return np.array([0.0, 0.3, -normal, 0.01, 0.0, 0.0])


def _reading(t, n):
    """The tared reading of a pad pressing n into the box with tangential t along sensor y
    (the environment's force on the tool is minus the pad's on the box)."""
    return np.array([0.0, -t, -n, 0.0, 0.0, 0.0])


STILL, UPRIGHT = np.zeros(3), np.eye(3)


def step(state, t=(1.0, 1.0), n=(12.0, 12.0), qp=(12.0, 12.0), v_ref=STILL,
         params=P, R=UPRIGHT):
    args = dict(dn=state["dn"], v_tool=state["v_tool"], f_l=state["f_l"], f_r=state["f_r"],
                wrench_qp_l=_qp(qp[0]), wrench_qp_r=_qp(qp[1]), ft_l=_reading(t[0], n[0]),
                ft_r=_reading(t[1], n[1]), v_ref=v_ref, R_l=R, R_r=R, mu=params.mu,
                rho_on=params.rho_on, k_up=params.k_up, k_down=params.k_down,
                grip_max=params.grip_max, tool_mass=params.tool_mass,
                tool_lag=params.tool_lag, smoothing=params.smoothing, boost=params.boost,
                period=params.period)
    r = {k: np.asarray(v).squeeze() for k, v in F(**args).items()}
    new = {"dn": float(r["dn_next"]), "v_tool": r["v_tool_next"], "f_l": r["f_l_next"],
           "f_r": r["f_r_next"]}
    return new, r


def settled(t=(1.0, 1.0), n=(12.0, 12.0)):
    """The state after the smoothing has converged on constant readings (no squeeze)."""
    return {"dn": 0.0, "v_tool": np.zeros(3), "f_l": np.array([0.0, t[0], n[0]]),
            "f_r": np.array([0.0, t[1], n[1]])}


def test_below_the_margin_the_readings_pass_unchanged():
    s = settled(t=(1.5, 1.2))  # utilisation 1.5 / (0.18 * 12) = 0.69 < 0.8
    for _ in range(50):
        s, r = step(s, t=(1.5, 1.2))
    assert s["dn"] == 0.0
    np.testing.assert_array_equal(r["wrench_des_l"], _qp(12.0))
    np.testing.assert_array_equal(r["wrench_des_r"], _qp(12.0))
    assert r["utilisation"][0] == pytest.approx(1.5 / (MU * 12.0), rel=1e-12)


def test_the_target_is_the_normal_force_that_restores_the_margin():
    """eq. G1-G2: the larger pad's t / (mu rho_on) less the QP's normal force."""
    t = (2.5, 2.0)
    s = settled(t=t)
    _, r = step(s, t=t)
    assert float(r["target"]) == pytest.approx(2.5 / (MU * RHO) - 12.0, rel=1e-12)


def test_the_squeeze_rises_as_the_first_order_filter_of_eq_g3():
    """Constant readings: dN_n = dN* (1 - (1 - k_up dt)^n), both pads alike (no boost: the
    measured normal force is what the readings say, so the boost sees the error dN)."""
    t = (2.5, 2.5)
    target = 2.5 / (MU * RHO) - 12.0
    nob = GripParams(boost=0.0)
    s = settled(t=t)
    for k in range(1, 31):
        s, r = step(s, t=t, params=nob)
        assert s["dn"] == pytest.approx(target * (1 - (1 - nob.k_up * DT) ** k), rel=1e-12)
    np.testing.assert_allclose(r["wrench_des_l"] - _qp(12.0), [0, 0, -s["dn"], 0, 0, 0],
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["wrench_des_l"] - _qp(12.0), r["wrench_des_r"] - _qp(12.0))


def test_it_returns_to_the_qps_value_at_k_down_when_the_margin_is_back():
    s = settled()
    s["dn"] = 6.0
    for k in range(1, 21):
        s, _ = step(s, params=GripParams(boost=0.0))
        assert s["dn"] == pytest.approx(6.0 * (1 - P.k_down * DT) ** k, rel=1e-12)


def test_grip_max_bounds_the_squeeze_per_pad():
    """A sliding pad (t = mu n) asks for ever more; the target stops at grip_max less the
    larger of the QP's normal forces."""
    s = settled(t=(15.0, 1.0), n=(12.0, 12.0))  # asks for 15 / (mu rho_on) = 104 N
    _, r = step(s, t=(15.0, 1.0), qp=(12.0, 20.0))
    assert float(r["target"]) == pytest.approx(P.grip_max - 20.0, rel=1e-12)


def test_the_boost_presses_by_k_b_times_the_normal_force_lag():
    """eq. G4 with dN >= 1 N (gate 1) and the pad's normal force 5 N below the desired."""
    s = settled(t=(1.0, 1.0), n=(12.0, 12.0))
    s["dn"] = 5.0
    s, r = step(s, t=(1.0, 1.0), n=(12.0, 12.0), params=GripParams(k_down=1.0))
    dn = s["dn"]
    lag = 12.0 + dn - 12.0
    assert r["wrench_des_l"][2] == pytest.approx(-12.0 - dn - P.boost * lag, rel=1e-12)


def test_the_tool_inertia_follows_the_lagged_reference():
    """eq. G0: a velocity step dv gives a = dv / T at once, and the pad force loses m_t a
    (here along sensor y, the reference's step rotated into the sensor frame by R)."""
    R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # world y = -sensor x
    s = settled(t=(0.0, 0.0))
    dv = np.array([0.0, 0.0, 0.03])  # up: the sensor z is world z here
    s2, r = step(s, t=(0.0, 0.0), v_ref=dv, R=R)
    a = 0.03 / P.tool_lag
    np.testing.assert_allclose(s2["v_tool"], dv * DT / P.tool_lag, rtol=1e-12)
    f_now = 12.0 - P.tool_mass * a  # the normal (z) component loses m_t a
    assert s2["f_l"][2] == pytest.approx(12.0 + DT / P.smoothing * (f_now - 12.0), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 20.0), st.floats(2.0, 60.0), st.floats(2.0, 60.0))
def test_the_added_squeeze_never_exceeds_its_bounds(t, n, qp):
    s = settled(t=(t, t), n=(n, n))
    for _ in range(5):
        s, r = step(s, t=(t, t), n=(n, n), qp=(qp, qp))
    assert 0.0 <= s["dn"] <= max(P.grip_max - qp, 0.0) + 1e-12
    assert math.isfinite(float(r["utilisation"][0]))


@pytest.mark.parametrize("field,value", [("mu", 0.0), ("rho_on", 1.5), ("k_up", 2000.0),
                                         ("smoothing", 1e-4), ("boost", -1.0),
                                         ("tool_mass", float("nan"))])
def test_bad_parameters_are_named(field, value):
    with pytest.raises(ValueError, match=f"grip {field}"):
        GripParams(**{field: value})
