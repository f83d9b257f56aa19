"""Issue 26: every FMU of one component, Python or native, FMI 2 or 3, declares the same
variables (names, value references, causalities, variabilities, types, units, starts;
strings and booleans included) and the same DefaultExperiment: from 0 to experiment A's stop
time in steps of the component's period; and given nothing but those starts, the Python and
the native contact QP publish the same wrenches (they differed by 7.63 N)."""

import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from fmu.components import BUILTIN
from fmu.export.build import KINDS
from fmu.native.catalog import LAWS

ROOT = Path(__file__).resolve().parents[2]
BOTH = [k for k in KINDS if k in LAWS]
#: the FMI 3 names of the FMI 2 types
_TYPE = {"Float64": "Real", "Int32": "Integer"}


def _variables(path) -> dict:
    """name -> what an importer reads of it (FMI 3 spelling as FMI 2's; time left out)."""
    out = {}
    for v in read_model_description(str(path)).modelVariables:
        if v.causality == "independent":
            continue
        t = _TYPE.get(v.type, v.type)
        start = float(v.start) if t == "Real" and v.start is not None else v.start
        out[v.name] = (v.valueReference, v.causality, v.variability, t, v.unit, start,
                       v.initial)
    return out


def _experiment(path) -> tuple:
    d = read_model_description(str(path)).defaultExperiment
    return float(d.startTime), float(d.stopTime), float(d.stepSize)


def _four(fmus, native_fmus, kind):
    return {"python 2": fmus[2] / f"{kind}.fmu", "python 3": fmus[3] / f"{kind}.fmu",
            "native 2": native_fmus[2] / f"{kind}.fmu", "native 3": native_fmus[3] / f"{kind}.fmu"}


def test_there_are_components_with_both_kinds_of_fmu():
    assert set(BOTH) >= {"reference", "observer", "mpc", "contact_qp", "admittance"}


#: a known gap: the native EMPC declares its two tables' fields as FMI parameters
#: (mpc.FIELD, contact.FIELD) where the Python EMPC FMU takes them in its JSON text
_NESTED = pytest.mark.xfail(reason="the native EMPC's parameters are mpc.FIELD / contact.FIELD "
                            "FMI variables; the Python EMPC FMU takes its tables in the JSON "
                            "parameters text (not yet one declaration)", strict=True)


@pytest.mark.parametrize("kind", [pytest.param(k, marks=_NESTED) if k == "empc" else k
                                  for k in BOTH])
def test_every_fmu_of_a_component_declares_the_same_variables(fmus, native_fmus, kind):
    """The Python FMUs have one more, the JSON text ``parameters`` last, whose only value a
    native FMU could take would be "{}" (a native law has no parameter without an FMI
    form)."""
    got = {k: _variables(p) for k, p in _four(fmus, native_fmus, kind).items()}
    py = got["python 2"]
    assert py["parameters"] == (len(py) - 1, "parameter", "fixed", "String", None, "{}",
                                "exact")
    component = {k: v for k, v in py.items() if k != "parameters"}
    assert got["python 3"] == py
    assert got["native 2"] == got["native 3"] == component
    kinds = {v[3] for v in component.values()}
    assert "Real" in kinds and len(component) == sum(v.size for v in BUILTIN[kind].variables)


@pytest.mark.parametrize("kind", BOTH)
def test_every_fmu_of_a_component_has_experiment_a_as_its_default_experiment(
        fmus, native_fmus, kind):
    stop = tomllib.loads((ROOT / "configs" / "experiment_a.toml").read_text())[
        "simulation"]["stop_time"]
    want = (0.0, float(stop), float(BUILTIN[kind].default_period))
    assert {k: _experiment(p) for k, p in _four(fmus, native_fmus, kind).items()} == {
        k: want for k in ("python 2", "python 3", "native 2", "native 3")}


def test_the_contact_qp_starts_in_the_home_pose_a_grasp_the_kinematics_can_use():
    """At its start inputs (the demand m g up, the home pose) the contact QP solves the demand
    exactly: the pads' tangential readings (sensor y, about vertical at the home pose) carry
    the box's weight, half each (physical balance, 1 % for the pose's tilt); at q = 0, the
    former start, the demand is out of reach (saturated)."""
    from fmu.components.contact_qp import ContactQPComponent

    def start_outputs(**inputs):
        c = ContactQPComponent()
        c.setup({})
        c.initialize()
        c.set_inputs(inputs)
        c.do_step(0.0, 0.1)
        return c.get_outputs()

    home = start_outputs()
    weight = 0.28 * 9.81
    assert home["unsolved"][0] == 0.0 and home["saturated"][0] == 0.0
    for side in "lr":
        assert abs(home[f"wrench_des_{side}"][1]) == pytest.approx(weight / 2, rel=1e-2)
    assert start_outputs(q_l=np.zeros(7), q_r=np.zeros(7))["saturated"][0] == 1.0


_SIMULATE = textwrap.dedent("""
    import json, os, sys
    from fmpy import simulate_fmu
    names = [f"wrench_des_{s}[{i}]" for s in "lr" for i in range(1, 7)]
    r = simulate_fmu(sys.argv[1], stop_time=0.3, output=names)
    print(json.dumps([[float(r[n][-1]) for n in names]]))
    sys.stdout.flush()
    os._exit(0)  # past pythonfmu's exit-time finalizer (PythonFMU issue 228)
""")


@pytest.mark.parametrize("version", [2, 3])
def test_the_python_and_the_native_contact_qp_agree_on_their_start_values(
        fmus, native_fmus, version):
    import json

    runs = []
    for folder in (fmus[version], native_fmus[version]):
        out = subprocess.run([sys.executable, "-c", _SIMULATE, str(folder / "contact_qp.fmu")],
                             capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        runs.append(np.array(json.loads(out.stdout.strip().splitlines()[-1])[0]))
    assert np.max(np.abs(runs[0])) > 1.0  # a real grasp, not zeros
    np.testing.assert_allclose(runs[1], runs[0], rtol=0, atol=1e-6)
