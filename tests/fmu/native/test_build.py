"""What a native FMU is made of: a model description fmpy finds no problem in, one binary
that links no Python and exports only FMI functions, no Python file; reproducible bytes;
and it runs in fmpy.simulate_fmu with its start values."""

import io
import re
import subprocess
import zipfile
from contextlib import redirect_stdout

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmu.native import build_native_fmu

PLATFORM = {2: "linux64", 3: "x86_64-linux"}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["toy", "arm"])
def test_archive_holds_the_description_and_one_binary(native, laws, key, version):
    """... and, since issue 26, its documentation (tests/fmu/test_documentation.py)."""
    name = laws[key].name
    with zipfile.ZipFile(native[key, version]) as z:
        code = [n for n in z.namelist() if not n.startswith("documentation/")]
        assert code == [f"binaries/{PLATFORM[version]}/{name}.so", "modelDescription.xml"]
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in z.infolist())


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["toy", "arm", "qrqp", "daqp"])
def test_binary_needs_no_python(native, key, version, tmp_path):
    with zipfile.ZipFile(native[key, version]) as z:
        z.extractall(tmp_path)
    so = next(tmp_path.glob("binaries/*/*.so"))
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower()
    libs = {m.split(".so")[0] for m in re.findall(r"^\s*(\S+\.so[.\d]*)", ldd, re.M)}
    assert libs <= {"linux-vdso", "libc", "libm", "/lib64/ld-linux-x86-64"}, libs
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=True).stdout
    exported = {line.split()[-1] for line in nm.splitlines() if " T " in line}
    assert exported and all(s.startswith(f"fmi{version}") for s in exported), exported
    undefined = subprocess.run(["nm", "-D", "--undefined-only", str(so)], capture_output=True,
                               text=True, check=True).stdout
    assert "Py" not in undefined


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["toy", "arm"])
def test_fmpy_validates_and_dumps(native, laws, key, version):
    assert validate_fmu(str(native[key, version])) == []
    out = io.StringIO()
    with redirect_stdout(out):
        fmpy.dump(str(native[key, version]))
    text = out.getvalue()
    assert "Co-Simulation" in text and f"{version}.0" in text
    for v in laws[key].variables:
        if v.causality != "parameter":
            assert (v.name if v.size == 1 else f"{v.name}[1]") in text


def test_model_description_says_units_dependencies_and_experiment(native):
    md = fmpy.read_model_description(str(native["toy", 3]))
    by = {v.name: v for v in md.modelVariables}
    assert by["u[1]"].unit == "m/s" and by["y[3]"].unit == "m"
    assert by["gain"].variability == "tunable" and by["period"].variability == "fixed"
    assert by["mode"].type == "String" and by["mode"].start == "add"
    assert md.defaultExperiment.stepSize == "0.001"
    assert [u.variable.name for u in md.outputs] == ["y[1]", "y[2]", "y[3]", "count"]
    assert all(u.dependencies == [] for u in md.outputs)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("version", [2, 3])
def test_simulate_fmu_runs_with_the_start_values(native, version):
    r = fmpy.simulate_fmu(str(native["toy", version]), stop_time=0.5)
    # y = t * gain * u with the starts gain = 2, u = (1, 2, -1); 500 steps of 1 ms
    np.testing.assert_allclose([r["y[1]"][-1], r["y[2]"][-1], r["y[3]"][-1]],
                               [1.0, 2.0, -1.0], atol=1e-12)
    assert r["count"][-1] == 500
    arm = fmpy.simulate_fmu(str(native["arm", version]), stop_time=0.5)
    assert len(arm) == 501 and np.all(np.isfinite(arm["qdot[1]"]))
    assert np.any(arm["qdot[2]"] != 0)  # the start wrench moves the arm


@pytest.mark.parametrize("version", [2, 3])
def test_same_law_gives_the_same_bytes_and_other_content_another_token(laws, native,
                                                                        tmp_path, version):
    again = build_native_fmu(laws["toy"], version, tmp_path)
    assert again.read_bytes() == native["toy", version].read_bytes()
    tokens = {fmpy.read_model_description(str(native[k, v])).guid
              for k in ("toy", "arm") for v in (2, 3)}
    assert len(tokens) == 4
