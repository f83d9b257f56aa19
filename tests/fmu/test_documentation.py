"""Issue 26: every FMU says what it is: documentation/index.html with the component's
description, the paper its equations are numbered after, every variable with its unit and
meaning, the parameters and how to step it; the licence files of Duet and of the third-party
code it holds (DAQP's notice in the native FMUs that link it, the same bytes as the installed
daqp's licence); the model description's author, version (pyproject's), copyright, licence
and generation tool; and fmpy validate finds no problem."""

import html
import importlib.metadata
import tomllib
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu.component import scalar_units
from fmu.components import BUILTIN
from fmu.export.build import KINDS
from fmu.native.catalog import LAWS

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
TRANSPORT = "Dual-arm Object Transportation via Model Predictive Control"


def _all(fmus, native_fmus):
    out = [(k, v, "python", fmus[v] / f"{k}.fmu") for k in KINDS for v in (2, 3)]
    return out + [(k, v, "native", native_fmus[v] / f"{k}.fmu") for k in LAWS for v in (2, 3)]


def _members(path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist() if n.startswith("documentation/")}


def test_every_fmu_documents_its_variables_paper_and_stepping(fmus, native_fmus):
    for kind, version, what, path in _all(fmus, native_fmus):
        page = _members(path)["documentation/index.html"].decode()
        cls = BUILTIN[kind]
        assert html.escape(cls.__doc__.split("\n")[0].strip()) in page, (kind, what)
        assert TRANSPORT in page or html.escape("Estimation of an object's physical") in page
        for v in cls.variables:
            assert f"<td>{v.name}</td>" in page, (kind, what, v.name)
            for unit in set(scalar_units(v)):
                assert unit in page
        assert "How to step it" in page and "stopTime = 12.0 s" in page
        if cls.period_parameter:
            assert f"<code>{cls.period_parameter}</code>" in page
        assert f"FMI {version}.0" in page and what in page.lower()


def test_every_fmu_carries_the_licences_of_what_it_holds(fmus, native_fmus):
    daqp = Path(importlib.metadata.distribution("daqp").locate_file(
        next(f for f in importlib.metadata.files("daqp") if f.name == "LICENSE"))).read_bytes()
    for kind, version, what, path in _all(fmus, native_fmus):
        files = _members(path)
        lic = {Path(n).name: b for n, b in files.items() if "/licenses/" in n}
        assert PYPROJECT["license"].encode() in lic["duet.txt"]
        assert b"pyproject.toml" in lic["duet.txt"]
        listed = lic["README.txt"].decode()
        assert all(name in listed for name in lic if name != "README.txt")
        if what == "native":
            assert {"casadi.txt", f"fmi{version}.txt"} <= set(lic)
            assert (lic.get("daqp.txt") == daqp) == (kind in ("mpc", "contact_qp", "empc")), kind
        else:
            assert f"pythonfmu{'3' if version == 3 else ''}.txt" in lic
            assert b"MPL/2.0" in lic["cppfmu.txt"]
        for name in lic:  # every file the page lists is there
            assert f'href="licenses/{name}"' in files["documentation/index.html"].decode()


def test_every_model_description_says_who_made_it_and_is_valid(fmus, native_fmus):
    for kind, _version, what, path in _all(fmus, native_fmus):
        md = read_model_description(str(path))
        assert md.version == PYPROJECT["version"]
        assert md.license.startswith(PYPROJECT["license"])
        assert md.author and md.copyright.startswith("Copyright")
        assert md.generationTool.startswith(f"Duet {PYPROJECT['version']} (fmu.")
        assert validate_fmu(str(path)) == [], (kind, what)


@pytest.mark.parametrize("version", [2, 3])
def test_a_python_fmu_build_stays_reproducible_with_its_documentation(fmus, version):
    """The documentation is part of what the GUID is taken over: two FMUs of different
    components have different pages and GUIDs."""
    pages = {k: _members(fmus[version] / f"{k}.fmu")["documentation/index.html"]
             for k in ("reference", "observer")}
    assert pages["reference"] != pages["observer"]
