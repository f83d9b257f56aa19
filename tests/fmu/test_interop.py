"""FMUs the way other tools and other FMUs meet Duet (issue 13): a raising or crashing FMU
under ``duet run``, the extraction folder and its size limit, the exit of a plain fmpy host."""

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fmu.importer import FMUComponent, FMUError

ROOT = Path(__file__).resolve().parents[2]

_FOREIGN_SLAVE = textwrap.dedent('''
    import ctypes
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class {name}(Fmi2Slave):
        """A foreign pythonfmu FMU that fails in doStep from t = 5 ms on."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.y = 0.0
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            if current_time >= 0.005:
                {action}
            self.y = current_time
            return True
''')


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """raiser.fmu raises in doStep; crasher.fmu takes its host down (a null read)."""
    from pythonfmu import FmuBuilder

    d = tmp_path_factory.mktemp("foreign")
    for name, action in (("raiser", 'raise RuntimeError(f"raiser: deliberate failure at '
                                    't = {current_time:g}")'),
                         ("crasher", "ctypes.string_at(0)")):
        src = d / "src" / f"{name}.py"
        src.parent.mkdir(exist_ok=True)
        src.write_text(_FOREIGN_SLAVE.format(name=name, action=action))
        FmuBuilder.build_FMU(src, dest=d)
        sys.modules.pop(name, None)
    return d


def _config(folder: Path, name: str, extra: str = "") -> Path:
    cfg = folder / f"{name}{'_iso' if extra else ''}.toml"
    cfg.write_text(textwrap.dedent(f"""
        [simulation]
        stop_time = 0.02
        base_step = 0.001

        [components.{name}]
        fmu = "{folder / name}.fmu"
        period = 0.001
        {extra}
    """))
    return cfg


def _duet(args, cwd, env=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=300)


def test_a_raising_fmu_ends_duet_run_as_failed_never_as_a_crash(foreign, tmp_path):
    """Six runs (main crashed with 139 in some of them: freeInstance after Fatal): each ends
    with exit code 3, the FMU's Python error, and the signals up to the failure."""
    cfg = _config(foreign, "raiser")
    codes = []
    for k in range(6):
        out = tmp_path / f"run{k}"
        r = _duet(["run", str(cfg), "--out", str(out), "--no-plots", "--no-progress"],
                  foreign)
        codes.append(r.returncode)
        assert "RuntimeError('raiser: deliberate failure at t = 0.005')" in r.stderr, r.stderr
        assert "status 4 (fatal)" in r.stderr
        t = pq.read_table(out / "signals.parquet")["time"].to_numpy()
        assert t[-1] == pytest.approx(0.005)  # everything computed before the failure
    assert codes == [3] * 6


def test_isolate_runs_an_fmu_that_crashes_its_host_in_a_child_process(foreign, tmp_path):
    crash = _config(foreign, "crasher")
    r = _duet(["run", str(crash), "--out", str(tmp_path / "plain"), "--no-plots",
               "--no-progress"], foreign)
    assert r.returncode == -11  # without isolate it takes Duet down (what isolate is for)
    iso = _config(foreign, "crasher", "isolate = true")
    r = _duet(["run", str(iso), "--out", str(tmp_path / "iso"), "--no-plots",
               "--no-progress"], foreign)
    assert r.returncode == 3, r.stderr
    assert "its process (isolate = true) was killed by SIGSEGV during doStep at t = 0.005 s" \
        in r.stderr
    r = _duet(["run", str(_config(foreign, "raiser", "isolate = true")), "--out",
               str(tmp_path / "iso_raise"), "--no-plots", "--no-progress"], foreign)
    assert r.returncode == 3 and "deliberate failure at t = 0.005" in r.stderr, r.stderr


def test_isolated_fmus_give_the_same_signals_as_in_process(fmus, tmp_path):
    from orchestrator.config import load
    from orchestrator.run import run

    sets = ["simulation.stop_time=0.3"]
    run(load(ROOT / "configs" / "experiment_a.toml", overrides=sets), tmp_path / "a",
        progress=False)
    cfg = load(ROOT / "configs" / "experiment_a.toml", overrides=sets)
    for name in ("reference", "observer"):
        c = cfg.data["components"][name]
        cfg.data["components"][name] = {**{k: v for k, v in c.items() if k != "kind"},
                                        "fmu": str(fmus[2] / f"{name}.fmu"), "isolate": True}
    run(cfg, tmp_path / "b", progress=False)
    a, b = (pq.read_table(tmp_path / x / "signals.parquet") for x in ("a", "b"))
    assert a.column_names == b.column_names
    for col in a.column_names:
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=col)


def test_config_checks_the_fmu_options(foreign):
    from orchestrator.config import ConfigError, load

    with pytest.raises(ConfigError, match=r"isolate: expected true or false"):
        load(_config(foreign, "raiser", 'isolate = "yes"'))
    with pytest.raises(ConfigError, match=r"max_unpacked_mb: expected a size in MiB in \(0, "):
        load(_config(foreign, "raiser", "max_unpacked_mb = 0"))
    cfg = _config(foreign, "raiser")
    text = cfg.read_text().replace(f'fmu = "{foreign}/raiser.fmu"', 'kind = "reference"') + \
        "isolate = true\n"
    bad = foreign / "kind_iso.toml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"isolate: only an FMU component"):
        load(bad)


def test_a_run_with_fmus_leaves_no_extraction_folder(fmus, tmp_path):
    """The folder goes at the very end of the process (after os._exit's flush), and one
    left by a process that died is removed by the next run."""
    tmp = tmp_path / "tmp"
    orphan = tmp / "duet_fmus_999999999_dead"  # no such process
    (orphan / "0_x").mkdir(parents=True)
    r = _duet(["run", str(ROOT / "configs" / "experiment_a.toml"), "--fmus", str(fmus[2]),
               "--set", "simulation.stop_time=0.01", "--out", str(tmp_path / "run"),
               "--no-plots", "--no-progress"], ROOT, env={"TMPDIR": str(tmp)})
    assert r.returncode == 0, r.stderr[-2000:]
    assert sorted(p.name for p in tmp.iterdir()) == []


def test_extraction_stops_at_the_size_limit_and_names_the_fmu(fmus, tmp_path):
    """A small archive that unpacks to 100 MiB (zeros deflate 1000:1)."""
    from fmu.importer.archive import MAX_UNPACKED

    assert MAX_UNPACKED == 1 << 30  # the default: 1 GiB per FMU
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(fmus[2] / "reference.fmu") as zin, \
            zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item))
        zout.writestr("resources/zeros.bin", bytes(100 << 20))
    assert bomb.stat().st_size < 1.2e6
    c = FMUComponent(bomb, "reference", max_unpacked=50 << 20)
    c.setup({})
    # 100 MiB of zeros plus the FMU's own (about 1 MiB) files
    with pytest.raises(FMUError, match=rf"FMU {bomb}: unpacks to 10[01]\.\d MiB, more than "
                       r"the limit of 50\.0 MiB"):
        c.initialize()
    c.terminate()
    ok = FMUComponent(bomb, "reference", max_unpacked=200 << 20)  # allowed more: it runs
    ok.setup({})
    ok.initialize()
    ok.terminate()


_PLAIN_HOST = textwrap.dedent("""
    import sys
    # a plain fmpy host: Duet's packages hidden from the import path
    sys.path[:] = [p for p in sys.path
                   if p and not (p.startswith({root!r}) and "site-packages" not in p)]
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
    from fmpy import simulate_fmu
    for path in {paths!r}:
        simulate_fmu(path, stop_time=0.01, output_interval=0.01,
                     start_values={{"t0": 0.02}} if "reference" in path else {{}})
    print("done", flush=True)
    # and it ends the ordinary way: exit handlers, static destructors, library finalizers
""")


@pytest.mark.skipif(not __import__("shutil").which("valgrind"), reason="needs valgrind")
@pytest.mark.slow  # valgrind: 20 s alone, 50 s beside the rest of the suite, per version
@pytest.mark.parametrize("version", [2, 3])
def test_a_plain_fmpy_host_exits_without_the_wrappers_invalid_read(fmus, tmp_path, version):
    """PythonFMU issue 228: at exit the wrapper's library destructor resets a shared_ptr
    its static destructor has already freed (valgrind: an invalid read in
    finalizePythonInterpreter; glibc aborts now and then). The slave resets it before the
    interpreter ends (fmu.export.host), so valgrind sees no such read."""
    script = _PLAIN_HOST.format(root=str(ROOT), paths=[str(fmus[version] / "reference.fmu")])
    r = subprocess.run(["valgrind", "--error-limit=no", sys.executable, "-c", script],
                       capture_output=True, text=True, cwd=tmp_path, timeout=600,
                       env={**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
                            "PYTHONMALLOC": "malloc"})
    assert r.returncode == 0 and "done" in r.stdout, r.stderr[-3000:]
    assert "ERROR SUMMARY" in r.stderr  # valgrind did watch
    assert "finalizePythonInterpreter" not in r.stderr
