"""A native FMU through fmpy: parameters of every type (the string as its code), a tunable
one changed between steps, and every refused call an Error with the message logged (the
host never crashes); the state through fmpy's own calls, refused by another FMU."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fixtures import native_reference as reference
from fixtures.fmi_host import Host
from fixtures.native_laws import random_inputs

ERROR = 3
Y = ["y[1]", "y[2]", "y[3]", "count"]


def _refused(host, call, *args, says: str):
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        call(*args)
    assert e.value.status == ERROR
    assert [s for s, _m in host.log] == [ERROR] and says in host.messages(), host.log


def _initialized(native, version, **params):
    host = Host(native["toy", version])
    host.enter_initialization()
    host.set(params)
    host.fmu.setBoolean([host.vr["enabled"]], [True])
    host.fmu.exitInitializationMode()
    return host


def _steps(host, inputs, t, h):
    out = []
    for u in inputs:
        host.set({f"u[{i + 1}]": x for i, x in enumerate(u["u"])})
        host.step(t, h)
        t += h
        out.append(host.get(Y))
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_and_tuning_reach_the_law(native, laws, version):
    law = laws["toy"]
    params = {"mode": "subtract", "scale": 3, "gain": 0.5}
    host = _initialized(native, version, **params)
    rng = np.random.default_rng(1)
    inputs = [random_inputs(law, rng) for _ in range(10)]
    got = _steps(host, inputs[:5], 0.0, 2e-3)
    host.set({"gain": 4.0})  # tunable: from the next step on
    got += _steps(host, inputs[5:], 0.01, 2e-3)
    want = reference.run(law, inputs, 2, params, tuned={5: {"gain": 4.0}})
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert want[0][0] * inputs[0]["u"][0] < 0  # 'subtract' did flip the sign
    if version == 3:
        assert host.get(["time"]) == [pytest.approx(0.02)]
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_state_through_fmpy(native, version):
    host = _initialized(native, version)
    _steps(host, [{"u": np.ones(3)}] * 3, 0.0, 1e-3)
    saved = host.get_state()
    after = _steps(host, [{"u": np.arange(3.0)}] * 4, 3e-3, 1e-3)
    host.set_state(host.deserialize(host.serialize(saved)))
    assert _steps(host, [{"u": np.arange(3.0)}] * 4, 3e-3, 1e-3) == after
    host.set_state(saved)
    host.set({"gain": 9.0})
    host.set_state(saved)  # the tunable parameter is part of the state
    assert _steps(host, [{"u": np.arange(3.0)}] * 4, 3e-3, 1e-3) == after
    _refused(host, host.deserialize, b"\0" * 10, says="a state of this FMU has")
    other = Host(native["arm", version])
    other.initialize()
    _refused(other, other.set_state, saved, says="one of another FMU")
    _refused(other, other.deserialize, host.serialize(saved), says="a state of this FMU has")
    other.free()
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_refused_calls_are_errors_with_a_message(native, version):
    host = Host(native["toy", version])
    _refused(host, host.get, ["y[1]"], says="get before enterInitializationMode")
    host.fmu.reset()
    _refused(host, host.set, {"mode": "multiply"},
             says="mode = 'multiply' is not one of 'add', 'subtract'")
    host.fmu.reset()
    host.enter_initialization()
    _refused(host, host.step, 0.0, 1e-3, says="doStep in initialization mode")
    host.fmu.reset()
    host.initialize()
    _refused(host, host.set, {"period": 2e-3}, says="period is a fixed parameter")
    host.fmu.reset()
    host.initialize()
    _refused(host, host.set, {"y[1]": 1.0}, says="y[1] is an output")
    host.fmu.reset()
    host.initialize()
    get_real = host.fmu.getReal if version == 2 else host.fmu.getFloat64
    _refused(host, get_real, [host.vr["mode"]], says="mode, a string variable, not a real")
    host.fmu.reset()
    host.initialize()
    _refused(host, host.step, 0.0, -1e-3, says="must be positive")
    _refused(host, host.step, 0.0, 1e-3, says="doStep after a failure")
    host.fmu.reset()
    host.enter_initialization()
    host.set({"period": 0.0})
    _refused(host, host.fmu.exitInitializationMode, says="the period must be positive")
    host.fmu.reset()
    host.initialize()
    host.step(0.0, 1e-3)  # a reset instance is as new
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_two_instances_of_a_qp_law_keep_their_own_memory(native, laws, version):
    """Each instance checks out its own memory of the generated QP solver: two instances
    stepped in turn with different inputs each give what the law gives alone."""
    key = "daqp" if version == 2 else "qrqp"
    law = laws[key]
    hosts = [Host(native[key, version], name=f"i{k}") for k in range(2)]
    for h in hosts:
        h.initialize()
    rng = np.random.default_rng(5)
    inputs = [[{"u": 300 * rng.standard_normal(3)} for _ in range(8)] for _ in hosts]
    got = [[], []]
    for k in range(8):
        for i, h in enumerate(hosts):
            h.set({f"u[{j + 1}]": x for j, x in enumerate(inputs[i][k]["u"])})
            h.step(k * 1e-3, 1e-3)
            got[i].append(h.get(["y[1]", "y[2]", "y[3]"]))
    for i, h in enumerate(hosts):
        np.testing.assert_allclose(got[i], reference.run(law, inputs[i]), rtol=0, atol=1e-12)
        h.free()
    assert not np.allclose(got[0], got[1])


@pytest.mark.parametrize("version", [2, 3])
def test_the_parameter_check_refuses_with_the_law_s_message(native, version):
    host = Host(native["toy", version])
    host.enter_initialization()
    host.set({"scale": 0})
    _refused(host, host.fmu.exitInitializationMode, says="scale must be positive")
    host.fmu.reset()
    host.initialize()
    host.step(0.0, 1e-3)
    saved = host.get_state()
    host.set({"gain": 1000.0})  # tunable, so accepted here; checked before the next step
    _refused(host, host.step, 1e-3, 1e-3, says="gain must be at most 100")
    host.set_state(saved)
    host.step(1e-3, 1e-3)
    host.free()


@pytest.mark.parametrize("version", [2, 3])
def test_an_input_guard_refuses_the_step_with_its_message_and_changes_nothing(native,
                                                                             version):
    """The guarded toy (fixtures/native_laws.py): u of norm above 10 is refused with the
    guard's message and u's values; a guard that shows no input gives its message alone;
    the refused step changes nothing, and a good step after a restored state goes on."""
    host = Host(native["guarded", version])
    host.initialize()
    host.step(0.0, 1e-3)
    before = host.get(Y)
    saved = host.get_state()
    host.set({"u[1]": 20.0, "u[2]": 0.25})
    _refused(host, host.step, 1e-3, 1e-3,
             says="toy_guarded: input u must be at most 10 in size, got [20, 0.25, -1]")
    assert host.get(Y) == before
    host.set_state(saved)
    host.set({"gain": 60.0})
    _refused(host, host.step, 1e-3, 1e-3,
             says="toy_guarded: input u[3] must not be negative with a gain above 50")
    assert "got [" not in host.messages()
    host.set_state(saved)
    host.set({"gain": 60.0, "u[3]": 1.0})  # u = (1, 2, 1): both guards pass
    host.step(1e-3, 1e-3)
    assert host.get(Y) == pytest.approx(
        [y + 1e-3 * 60.0 * u for y, u in zip(before[:3], (1.0, 2.0, 1.0), strict=True)]
        + [2.0], rel=1e-15)
    host.free()
