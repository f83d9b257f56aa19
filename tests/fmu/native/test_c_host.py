"""A native FMU in a C host that has no Python (host.c): its outputs are those of the law's
casadi Function evaluated in Python (1e-12), a restored or deserialized state repeats the
steps after the save, and refused calls give Error with the message through the logger."""

import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from . import reference
from .laws import random_inputs

ERROR = 3


def run_host(host, fmu, law, tmp_path, inputs, h, bad_h, bench=0):
    """The host's report: {"y": [outputs per step], other key: the rest of its line}."""
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path)
    so = next(tmp_path.glob("binaries/*/*.so"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = [v for v in law.variables if v.causality == "input"]
    in_vrs = [vr[s] for v in ins for s in _names(v)]
    out_vrs = [s.valueReference for s in md.modelVariables if s.causality == "output"]
    stdin = "".join(" ".join(repr(float(x)) for v in ins for x in u[v.name]) + "\n"
                    for u in inputs)
    cmd = [str(host), str(so), md.guid, ",".join(map(str, in_vrs)),
           ",".join(map(str, out_vrs)), str(len(inputs)), repr(h), repr(bad_h)]
    run = subprocess.run(cmd + ([str(bench)] if bench else []), input=stdin,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    report = {"y": []}
    for line in run.stdout.splitlines():
        key, _, rest = line.partition(" ")
        if key == "y":
            report["y"].append(np.array([float(x) for x in rest.split()[1:]]))
        else:
            report[key] = rest
    return report


def _names(v):
    from fmu.component import scalar_names
    return scalar_names(v)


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
