"""The native reference, observer and admittance FMUs (fmu.native.laws) as drop-in
replacements: built by ``duet build-fmus --native``, each replayed on experiment A's
recorded inputs through the FMU adapter and in the C host against its in-process component
(1e-9 relative plus 1e-12 absolute on every output, FMI 2 and 3; observed: bit-equal),
valid, Python-free, simulated by fmpy, their state saved and restored, and their refusals
Errors with a message."""

from __future__ import annotations

import re
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fixtures.c_host import run_host
from fixtures.fmi_host import Host
from fmu.components.admittance import AdmittanceComponent
from fmu.components.observer import ObserverComponent
from fmu.components.reference import ReferenceComponent
from fmu.importer.adapter import FMUComponent
from fmu.native.catalog import native_law
from orchestrator.cli import main

from ..test_compiled_components import DATA, REF_PARAMS, inputs_of

KINDS = ("reference", "observer", "admittance")
CLASSES = {"reference": ReferenceComponent, "observer": ObserverComponent,
           "admittance": AdmittanceComponent}
ERROR = 3


@pytest.fixture(scope="module")
def duet_fmus(tmp_path_factory):
    """{(kind, FMI version): path}, built by ``duet build-fmus --native``."""
    root = tmp_path_factory.mktemp("duet_native")
    for v in (2, 3):
        kinds = [a for k in KINDS for a in ("--kind", k)]
        assert main(["build-fmus", "--native", "--fmi", str(v), "--out",
                     str(root / f"fmi{v}"), *kinds]) == 0
    return {(k, v): root / f"fmi{v}" / f"{k}.fmu" for k in KINDS for v in (2, 3)}


def _pair(cls, path, params):
    comp, fmu = cls(), FMUComponent(path, cls.__name__)
    for c in (comp, fmu):
        c.setup(params)
        c.initialize()
    return comp, fmu


def _close(got, want, what):
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=1e-9, atol=1e-12, err_msg=f"{what}: {k}")


CASES = {
    "observer": ("observer", {}, 1e-3),
    "observer commanded, 2 ms": ("observer", {"force_input": "commanded",
                                              "release_height": 0.002}, 2e-3),
    "admittance": ("admittance", {}, 1e-3),
    "admittance slower arms": ("admittance", {"velocity_limit_scale": 0.3,
                                              "damping_max": 0.08}, 1e-3),
    "reference": ("reference", {}, 1e-3),
    "reference with lift, 0.7 ms": ("reference", REF_PARAMS, 7e-4),
}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_native_fmu_equals_the_component_on_experiment_a(duet_fmus, case, version):
    kind, params, h = CASES[case]
    comp, fmu = _pair(CLASSES[kind], duet_fmus[kind, version], params)
    _close(fmu.get_outputs(), dict(comp.get_outputs()), "initial outputs")
    moved = set()
    for i in range(len(DATA["t"])):
        inp = inputs_of(kind, i)
        for c in (comp, fmu):
            c.set_inputs(inp)
            c.do_step(i * h, h)
        want = dict(comp.get_outputs())
        _close(fmu.get_outputs(), want, f"{case}, step {i}")
        moved |= {k for k, v in want.items() if np.any(v != 0)}
        if kind == "admittance" and i == 300:  # a tunable damping, the law's memory kept
            for c in (comp, fmu):
                c.tune({"B": [150.0] * 6})
    assert moved == set(comp.get_outputs())  # every output was exercised
    for c in (comp, fmu):
        c.terminate()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_valid_python_free_and_simulated(duet_fmus, kind, version, tmp_path):
    path = duet_fmus[kind, version]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path)
    so = next(tmp_path.glob("binaries/*/*.so"))
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = {m.split(".so")[0] for m in re.findall(r"^\s*(\S+\.so[.\d]*)", ldd, re.M)}
    assert libs <= {"linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64"}, libs
    nm = subprocess.run(["nm", "-D", str(so)], capture_output=True, text=True,
                        check=True).stdout
    assert "python" not in (ldd + nm).lower() and " Py" not in nm
    r = fmpy.simulate_fmu(str(path), stop_time=0.5)
    assert len(r) == 501 and all(np.all(np.isfinite(r[n])) for n in r.dtype.names)
    names = {v.name for v in fmpy.read_model_description(str(path)).modelVariables}
    comp = {s for v in CLASSES[kind].variables
            for s in ([v.name] if v.size == 1 else [f"{v.name}[{k + 1}]"
                                                    for k in range(v.size)])}
    assert names - {"time"} == comp  # the component's variables, scalar by scalar


def _inputs(host, kind, i):
    vals = {}
    for name, v in inputs_of(kind, i).items():
        vals.update({f"{name}[{k + 1}]": x for k, x in enumerate(v)})
    host.set(vals)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_a_restored_state_repeats_the_steps(duet_fmus, kind, version):
    host = Host(duet_fmus[kind, version])
    host.initialize()
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    t = 0.0
    for i in range(0, 420, 7):  # past the observer's release
        if kind != "reference":
            _inputs(host, kind, i)
        host.step(t, 1e-3)
        t += 1e-3
    saved = host.get_state()

    def steps(t):
        got = []
        for i in range(420, 440):
            if kind != "reference":
                _inputs(host, kind, i)
            host.step(t, 1e-3)
            t += 1e-3
            got.append(host.get(outs))
        return got

    first = steps(t)
    host.set_state(saved)
    assert steps(t) == first
    host.set_state(host.deserialize(host.serialize(saved)))
    assert steps(t) == first
    assert first[0] != first[-1]
    host.free()


def _refused(host, call, *args, says):
    host.log.clear()
    with pytest.raises(FMICallException) as e:
        call(*args)
    assert e.value.status == ERROR
    assert [s for s, _m in host.log] == [ERROR] and says in host.messages(), host.log


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", ["observer", "admittance"])
def test_a_step_off_the_period_and_a_bad_pose_are_errors(duet_fmus, kind, version):
    host = Host(duet_fmus[kind, version])
    host.initialize()
    _refused(host, host.step, 0.0, 1.5e-3, says="is not a whole multiple of the period")
    host.fmu.reset()
    host.initialize()
    host.step(0.0, 3e-3)  # a multiple of the period: three law steps
    pose = host.get([f"box_pose[{i}]" for i in range(1, 8)])
    host.set({"box_pose[4]": 0.5})  # not a unit quaternion: the component's words
    pose[3] = 0.5
    got = ", ".join(f"{v:.10g}" for v in pose)
    _refused(host, host.step, 3e-3, 1e-3,
             says=f"{kind}: input box_pose must be a position and a unit quaternion "
                  f"(w, x, y, z), got [{got}]")
    host.free()


CHECKS = {
    "admittance": ({"B[2]": 2500.0}, "B dt / M >= 2 makes the discrete loop unstable"),
    "observer": ({"beta[1]": 0.0}, "observer beta must be three positive gains"),
    "reference": ({"lift": 0.02, "lift_start": 2.0, "t0": 1.0},
                  "lift_start must be in [0, t0)"),
}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_the_component_s_parameter_checks_refuse_initialization(duet_fmus, kind, version):
    host = Host(duet_fmus[kind, version])
    host.enter_initialization()
    values, says = CHECKS[kind]
    host.set(values)
    _refused(host, host.fmu.exitInitializationMode, says=says)
    host.fmu.reset()
    host.initialize()
    host.step(0.0, 1e-3)
    if kind == "admittance":  # B is tunable: a bad value is refused before the next step
        host.set({"B[1]": 5000.0})
        _refused(host, host.step, 1e-3, 1e-3, says="B dt / M >= 2")
    host.free()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_the_c_host_steps_as_the_component_does(duet_fmus, c_host, tmp_path, kind, version):
    """No Python in the process: host.c on the recorded inputs (every 5th), 1 ms steps."""
    law = native_law(kind)
    steps = range(0, len(DATA["t"]), 5)
    inputs = [{v.name: v.start_value() for v in law.variables if v.causality == "input"}
              | inputs_of(kind, i) for i in steps]
    rep = run_host(c_host[version], duet_fmus[kind, version], law, tmp_path, inputs, 1e-3,
                   1.5e-3)
    comp = CLASSES[kind]()
    comp.setup({})
    comp.initialize()
    names = [v.name for v in law.variables if v.causality == "output"]
    for k, u in enumerate(inputs):
        comp.set_inputs(u)
        comp.do_step(k * 1e-3, 1e-3)
        out = comp.get_outputs()
        np.testing.assert_allclose(rep["y"][k], np.concatenate([out[n] for n in names]),
                                   rtol=1e-9, atol=1e-12, err_msg=f"{kind}, step {k}")
    assert rep["state"] == "same" and rep["serialized"].startswith("same")
