"""A native FMU in a C host that has no Python (host.c): its outputs are those of the law's
casadi Function evaluated in Python (1e-12), a restored or deserialized state repeats the
steps after the save, and refused calls give Error with the message through the logger."""


import numpy as np
import pytest

from fixtures import native_reference as reference
from fixtures.c_host import run_host
from fixtures.native_laws import random_inputs

ERROR = 3


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key,substeps", [("toy", 3), ("arm", 1), ("qrqp", 2), ("daqp", 2)])
def test_c_host_steps_as_casadi_does(native, laws, c_host, tmp_path, key, substeps, version):
    law = laws[key]
    rng = np.random.default_rng(7)
    inputs = [random_inputs(law, rng) for _ in range(30)]
    P = law.period_value()
    rep = run_host(c_host[version], native[key, version], law, tmp_path, inputs,
                   substeps * P, 1.5 * P)
    want = reference.run(law, inputs, substeps)
    assert len(rep["y"]) == len(want)
    for got, exp in zip(rep["y"], want, strict=True):
        np.testing.assert_allclose(got, exp, rtol=0, atol=1e-12)
    assert not np.allclose(want[0], want[-1])  # the inputs and the state did move them


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["toy", "arm", "qrqp", "daqp"])
def test_c_host_state_and_errors(native, laws, c_host, tmp_path, key, version):
    law = laws[key]
    rng = np.random.default_rng(3)
    inputs = [random_inputs(law, rng) for _ in range(4)]
    P = law.period_value()
    rep = run_host(c_host[version], native[key, version], law, tmp_path, inputs, P, 1.5 * P)
    assert rep["state"] == "same"
    assert rep["serialized"].startswith("same")
    status, logged, msg = rep["badstep"].split(" ", 2)
    assert (int(status), int(logged)) == (ERROR, 1)
    assert "is not a whole multiple of the period" in msg and law.name in msg
    assert rep["revived"] == "0"  # a restored state makes the failed instance usable again
    status, logged, msg = rep["badvr"].split(" ", 2)
    assert (int(status), int(logged)) == (ERROR, 1) and "no variable" in msg
    status, logged, msg = rep["nan"].split(" ", 2)
    assert (int(status), int(logged)) == (ERROR, 1) and "is not a finite value" in msg
    assert rep["null"] == f"{ERROR} {ERROR}"  # no instance: Error, no crash
