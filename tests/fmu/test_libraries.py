"""The compiled laws an FMU carries (fmu.export.libraries): in its bundle, in its fingerprint,
found there by the bundled controller.codegen in a host without a C compiler."""

import json
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from controller import codegen
from fmu.component import Component, Variable
from fmu.export.build import KINDS, build_fmus
from fmu.export.libraries import probe, used_by
from fmu.importer import FMUComponent

ROOT = Path(__file__).resolve().parents[2]


def _function(name: str) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [2 * ca.sin(x) + x ** 2 - ca.exp(-x[0]) * x[2]])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty codegen cache of this test's own; skips when the machine has no compiler."""
    monkeypatch.setenv("DUET_CODEGEN_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("DUET_CODEGEN", raising=False)
    if codegen.compiler() is None:
        pytest.skip("no C compiler: nothing is compiled, nothing to carry")
    return tmp_path / "cache"


_HOST = textwrap.dedent("""
    import importlib, json, os, sys
    # a foreign tool's Python: no Duet on the path, no C compiler on PATH
    sys.path[:] = [p for p in sys.path
                   if p and not (p.startswith({root!r}) and "site-packages" not in p)]
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
    from fmpy import extract, read_model_description
    from fmpy.fmi{v} import FMU{v}Slave
    md = read_model_description({path!r})
    d = str(extract({path!r}))
    fmu = FMU{v}Slave(guid=md.guid, unzipDirectory=d,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    fmu.instantiate()
    pkg = json.load(open(os.path.join(d, "resources", "duet_bundle.json")))["package"]
    cg = importlib.import_module(pkg + ".controller.codegen")
    import casadi as ca
    f = ca.Function.deserialize({serial!r})
    g = cg.compiled(f)
    x = [0.3, -1.2, 2.5]
    print(cg.compiler() is None, json.dumps({{k: str(p) for k, p in cg.used.items()}}))
    print(str(cg.cache_dir()).startswith(d), flush=True)
    print(repr(float(g(x)[1])), repr(float(f(x)[1])), flush=True)
    os._exit(0)
""")


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_carries_its_libraries_and_its_codegen_loads_them_without_a_compiler(
        cache, tmp_path, version):
    """The library the build is given lands in the bundle's build/casadi with its manifest and
    its SHA-256 in duet_bundle.json; two builds give the same bytes; in a host with no C
    compiler the bundled codegen finds it in the extraction folder and loads it (without
    it, it would fall back to the interpreter and load nothing)."""
    f = _function("duet_carry_test")
    so = codegen.build(f)
    stem = codegen.library_name(f)
    builds = []
    for out in (tmp_path / "a", tmp_path / "b"):
        builds += build_fmus(version, out, kinds=("observer",), log=lambda *_: None,
                             libraries=lambda kind: {stem: so})
    assert builds[0].read_bytes() == builds[1].read_bytes()
    with zipfile.ZipFile(builds[0]) as z:
        info = json.loads(z.read("resources/duet_bundle.json"))
        folder = f"resources/{info['package']}/build/casadi/"
        assert z.read(folder + f"{stem}.so") == so.read_bytes()
        assert z.read(folder + "bundled.txt").decode().split() == [f"{stem}.so"]
    import hashlib

    assert info["libraries"] == {stem: hashlib.sha256(so.read_bytes()).hexdigest()}
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "CC", "DUET_CODEGEN_DIR", "DUET_CODEGEN")}
    env["PATH"] = os.path.dirname(sys.executable)
    script = _HOST.format(root=str(ROOT), v=version, path=str(builds[0]), serial=f.serialize())
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    no_compiler, used = lines[0].split(" ", 1)
    assert no_compiler == "True"
    assert list(json.loads(used)) == [stem]
    assert lines[1] == "True"  # the cache is the extraction folder's
    a, b = lines[2].split()
    assert a == b  # the compiled library and the interpreter agree


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_whose_library_was_changed_refuses_to_instantiate(cache, tmp_path, version):
    """The fingerprint covers the libraries' bytes: a changed one is a stale FMU."""
    f = _function("duet_stale_library_test")
    so, stem = codegen.build(f), codegen.library_name(f)
    (fmu,) = build_fmus(version, tmp_path / "a", kinds=("observer",), log=lambda *_: None,
                        libraries=lambda kind: {stem: so})
    changed = tmp_path / "observer.fmu"
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(changed, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            zout.writestr(item, data + b"\0" if item.filename.endswith(f"{stem}.so") else data)
    c = FMUComponent(changed, "observer")
    c.setup({})
    with pytest.raises(ValueError, match="bundled Duet sources and libraries .* are not the "
                       "ones it was built from"):
        c.initialize()
    c.terminate()


class _Compiles(Component):
    """A component whose initialize compiles a law (codegen.compiled)."""

    variables = (Variable("y", "output", 1, "1", "the law at [1, 2, 3]"),)

    def initialize(self) -> None:
        g = codegen.compiled(_function("duet_used_by_test"))
        self._out = {"y": np.array([float(g([1.0, 2.0, 3.0])[0])])}

    def do_step(self, t: float, h: float) -> None:
        pass

    def get_outputs(self) -> dict:
        return self._out


def test_used_by_names_the_libraries_a_component_loads(cache):
    f = _function("duet_used_by_test")
    assert used_by(_Compiles) == {codegen.library_name(f): str(cache / (
        codegen.library_name(f) + ".so"))}


def test_each_fmu_carries_what_its_component_loads_in_a_fresh_python(fmus):
    """The session's FMUs carry exactly the libraries the probe finds for their kind."""
    for kind in KINDS:
        found = probe(kind)
        assert all(p.is_file() for p in found.values()), kind
        with zipfile.ZipFile(fmus[2] / f"{kind}.fmu") as z:
            info = json.loads(z.read("resources/duet_bundle.json"))
        assert sorted(info["libraries"]) == sorted(found), kind
