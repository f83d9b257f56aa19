"""A law fed the FMU's time (role ("time", "time")): without a period it is one evaluation
at t + h for any h > 0 and holds y(t_start) after initialization; with a period the k-th
internal step sees t + (k + 1) P. A law without a period may have states (then it is not
evaluated at initialization)."""

import dataclasses

import casadi as ca
import fmpy
import pytest

from fixtures.fmi_host import Host
from fmu.component import Variable
from fmu.native import NativeLaw, build_native_fmu

U = Variable("u", "input", 1, "1", "offset", start=0.5)
Y = Variable("y", "output", 2, "1", "t and t^2 + u")


def clock_law() -> NativeLaw:
    """y = (t, t^2 + u): a function of time, no period."""
    t, u = ca.SX.sym("t"), ca.SX.sym("u")
    f = ca.Function("clock_step", [t, u], [ca.vertcat(t, t * t + u)], ["t", "u"], ["y"])
    return NativeLaw(name="clock", step=f, roles={"t": ("time", "time"), "u": ("input", "u")},
                     outputs={"y": ("output", "y")}, period=None, initial_state={},
                     variables=(U, Y))


def summing_law() -> NativeLaw:
    """x' = x + t at each internal step of P = 1 ms; y = (x', t)."""
    t, x = ca.SX.sym("t"), ca.SX.sym("x")
    f = ca.Function("sum_step", [x, t], [x + t, ca.vertcat(x + t, t)], ["x", "t"],
                    ["x_next", "y"])
    return NativeLaw(name="summing", step=f, roles={"x": ("state", "x"), "t": ("time", "time")},
                     outputs={"x_next": ("state", "x"), "y": ("output", "y")}, period=1e-3,
                     initial_state={"x": (0.0,)}, variables=(Y,))


@pytest.fixture(scope="module")
def timed(tmp_path_factory):
    root = tmp_path_factory.mktemp("timed")
    return {(law.name, v): build_native_fmu(law, v, root / f"fmi{v}")
            for law in (clock_law(), summing_law()) for v in (2, 3)}


@pytest.mark.parametrize("version", [2, 3])
def test_a_law_without_period_is_y_of_t_plus_h_for_any_h(timed, version):
    host = Host(timed["clock", version])
    host.initialize()
    assert host.get(["y[1]", "y[2]"]) == [0.0, 0.5]  # y(t_start) before any step
    t = 0.0
    for h in (3e-4, 1.7e-3, 0.25):
        host.set({"u": 2.0})
        host.step(t, h)
        t += h
        assert host.get(["y[1]", "y[2]"]) == [t, t * t + 2.0]
    host.free()
    md = fmpy.read_model_description(str(timed["clock", version]))
    assert md.defaultExperiment.stepSize == "0.001"
    r = fmpy.simulate_fmu(str(timed["clock", version]), stop_time=0.5, output_interval=0.1)
    assert r["y[1]"][-1] == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize("version", [2, 3])
def test_each_internal_step_sees_its_own_time(timed, version):
    host = Host(timed["summing", version])
    host.initialize()
    host.step(0.0, 3e-3)  # internal steps at 1, 2, 3 ms
    assert host.get(["y[1]", "y[2]"]) == pytest.approx([6e-3, 3e-3], abs=1e-18)
    host.free()


def test_a_law_without_period_may_have_states_and_needs_the_time_role_right():
    """States without a period (the contact QP's last solved forces) are accepted."""
    assert dataclasses.replace(summing_law(), period=None).state_sizes() == {"x": 1}
    with pytest.raises(ValueError, match=r"the time role is \('time', 'time'\)"):
        law = clock_law()
        dataclasses.replace(law, roles={**law.roles, "t": ("time", "now")})
