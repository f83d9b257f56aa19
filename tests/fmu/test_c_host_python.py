"""Issue 26: a Python FMU in a C host (python_host.c, the wrapper starts the interpreter), set
up as the README says (libpython preloaded, both site-packages folders on PYTHONPATH), steps,
is freed and the host exits 0, ten times in a row (it crashed at exit 18 runs out of 20:
casadi Functions in module-level caches freed after casadi's statics); and an FMU whose host
Python misses a package (numpy hidden) refuses the instantiation with a message naming it
(FMI 3 crashed in fmi3InstantiateCoSimulation)."""

import glob
import os
import site
import subprocess
import sysconfig
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fixtures.c_host import compile_host

PLATFORM = {2: "linux64", 3: "x86_64-linux"}
KIND = "observer"  # its laws live in module-level caches (controller.laws.symbolic)


def libpython() -> Path | None:
    """The shared libpython of this Python (None for a static build)."""
    name = sysconfig.get_config_var("INSTSONAME") or ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / name
    return path if name.endswith(tuple(f".so{s}" for s in ("", ".1.0"))) and path.is_file() \
        else None


def host_env(extra: list[str] = ()) -> dict:
    """The C host's environment as the README says: libpython preloaded; PYTHONPATH with
    the site-packages folders and, for the packages cmeel installs (proxsuite), the one in
    cmeel.prefix (a .pth file puts it on sys.path, which PYTHONPATH entries do not read)."""
    folders = [*extra, *site.getsitepackages()]
    for sp in site.getsitepackages():
        folders += sorted(glob.glob(os.path.join(sp, "cmeel.prefix", "lib", "python3*",
                                                 "site-packages")))
    return dict(os.environ, LD_PRELOAD=str(libpython()), PYTHONPATH=os.pathsep.join(folders))


@pytest.fixture(scope="module")
def python_host(tmp_path_factory):
    """{FMI version: the compiled host}."""
    if libpython() is None:
        pytest.skip("this Python has no shared libpython to preload")
    return compile_host(Path(__file__).with_name("python_host.c"),
                        tmp_path_factory.mktemp("python_host"))


def _run(host, fmu: Path, folder: Path, env: dict, steps: int = 20):
    if not folder.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
    md = read_model_description(str(fmu))
    binary = folder / "binaries" / PLATFORM[int(md.fmiVersion[0])] / f"{KIND}.so"
    return subprocess.run([str(host), str(binary), str(folder / "resources"), md.guid,
                           str(steps), "0.001"], capture_output=True, text=True, env=env,
                          timeout=300)


@pytest.mark.parametrize("version", [2, 3])
def test_a_c_host_steps_frees_and_exits_cleanly_ten_times(fmus, python_host, tmp_path,
                                                          version):
    fmu, env = fmus[version] / f"{KIND}.fmu", host_env()
    codes = []
    for _ in range(10):
        r = _run(python_host[version], fmu, tmp_path / "fmu", env)
        codes.append(r.returncode)
        assert "done 20 steps" in r.stdout, r.stdout + r.stderr[-2000:]
    assert codes == [0] * 10


@pytest.mark.parametrize("version", [2, 3])
def test_a_missing_package_refuses_the_instantiation_with_its_name(fmus, python_host,
                                                                    tmp_path, version):
    hide = tmp_path / "hide" / "numpy"
    hide.mkdir(parents=True)
    (hide / "__init__.py").write_text("raise ModuleNotFoundError(\"No module named 'numpy'\", "
                                      "name='numpy')\n")
    r = _run(python_host[version], fmus[version] / f"{KIND}.fmu", tmp_path / "fmu",
             host_env([str(tmp_path / "hide")]))
    assert r.returncode == 1, (r.returncode, r.stdout, r.stderr[-2000:])  # no signal
    assert "Instantiate" in r.stdout and "NULL" in r.stdout
    assert f"{KIND}: this FMU cannot import numpy" in r.stdout
    assert "resources/requirements.txt" in r.stdout
