"""``duet export CONFIG --format osp|ssp --native``: the controller as native FMUs (the MPC and
the contact QP as one native chain), the plant as its Python FMU; libcosim runs it to the
end and the box is held as in Duet's own run with the same native FMUs (``--fmus``)."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from fmpy.validation import validate_fmu

from fmu.export.build import BUNDLE_INFO, DEFAULT_OUT
from fmu.native.catalog import DEFAULT_OUT as NATIVE_OUT
from fmu.native.catalog import build_native_fmus
from orchestrator.cli import main
from orchestrator.config import load
from orchestrator.run import run

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENT_A = ROOT / "configs" / "experiment_a.toml"
STOP = 0.5
CONTROLLER = ("reference", "observer", "admittance", "mpc", "contact_qp")


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    """The export's build folder; its ``native`` folder has every controller kind's native
    FMU too (Duet's own run takes them from there)."""
    root = tmp_path_factory.mktemp("native_export")
    build_native_fmus(2, root / "native", kinds=CONTROLLER, log=lambda *_: None)
    return root


@pytest.fixture
def cli(build_dir, monkeypatch):
    """``duet`` with its default build folders in ``build_dir``."""
    monkeypatch.setitem(DEFAULT_OUT, 2, build_dir)
    monkeypatch.setitem(NATIVE_OUT, 2, build_dir / "native")
    return main


def _duet_run(build_dir, tmp_path) -> tuple[list[str], np.ndarray]:
    cfg = load(EXPERIMENT_A, overrides=[f"simulation.stop_time={STOP}"],
               fmu_dir=build_dir / "native")
    assert {c.get("fmu", "").rsplit("/", 1)[-1] for c in cfg.data["components"].values()} \
        >= {f"{k}.fmu" for k in CONTROLLER}
    run(cfg, tmp_path / "duet", progress=False)
    t = pq.read_table(tmp_path / "duet" / "signals.parquet")
    return t.column_names, np.column_stack([t[c].to_numpy() for c in t.column_names])


def _python_free(fmu: Path, tmp_path: Path) -> bool:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(tmp_path / fmu.stem)
    so = next((tmp_path / fmu.stem).glob("binaries/linux64/*.so"))
    ldd = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    return "python" not in ldd.lower()


@pytest.mark.parametrize("fmt", ["osp", "ssp"])
def test_libcosim_runs_the_native_export_like_duet(cli, build_dir, tmp_path, fmt, capsys):
    from .libcosim_run import run_osp

    out = tmp_path / fmt
    assert cli(["export", str(EXPERIMENT_A), "--format", fmt, "--native", "--out", str(out),
                "--set", f"simulation.stop_time={STOP}"]) == 0
    assert "duet export" not in capsys.readouterr().err  # nothing dropped, no fallback
    system = out if fmt == "osp" else out / "experiment_a.ssp"
    if fmt == "osp":
        native = [out / f"{n}.fmu" for n in ("reference", "observer", "admittance",
                                              "mpc_contact_qp")]
        for f in native:
            assert validate_fmu(str(f)) == [], f.name
            assert _python_free(f, tmp_path), f.name
    names, values = _duet_run(build_dir, tmp_path)
    signals = [n for n in names if n.startswith("plant.")]
    lc = run_osp(system, None, 0.001, signals, record_every=10)
    assert lc["time"][-1] == STOP
    rows = np.searchsorted(values[:, 0], lc["time"])
    np.testing.assert_array_equal(values[rows, 0], lc["time"])
    diff = {s: float(np.max(np.abs(values[rows, names.index(s)] - lc[s]))) for s in signals}
    worst = max(diff, key=diff.get)
    assert diff[worst] <= 1e-12, (worst, diff[worst])  # observed: 0.0 (bit for bit)
    assert lc["plant.dropped"][-1] == 0 and lc["plant.box_pos[3]"][-1] > 0.30


def test_a_chain_member_without_a_native_law_is_refused_or_python(cli, tmp_path, capsys,
                                                                  monkeypatch):
    """A chain member without a native law (mode empc_neso_ac's EMPC with its native law
    taken out of the catalog): exit 2 naming it, nothing written; with --allow-lossy the
    Python chain FMU and a warning."""
    import fmu.native.catalog

    monkeypatch.delitem(fmu.native.catalog.LAWS, "empc")
    args = ["export", str(EXPERIMENT_A), "--format", "osp", "--native", "--out",
            str(tmp_path / "osp"), "--set", 'simulation.mode="empc_neso_ac"']
    assert cli(args) == 2
    err = capsys.readouterr().err
    assert "empc has no native law" in err and "--allow-lossy" in err
    assert not (tmp_path / "osp").exists()
    assert cli([*args, "--allow-lossy"]) == 0
    err = capsys.readouterr().err
    assert "empc has no native law" in err and "the Python chain FMU is used" in err
    with zipfile.ZipFile(tmp_path / "osp" / "empc.fmu") as z:
        assert f"resources/{BUNDLE_INFO}" in z.namelist()  # a Python FMU of Duet's
    with zipfile.ZipFile(tmp_path / "osp" / "reference.fmu") as z:
        assert f"resources/{BUNDLE_INFO}" not in z.namelist()  # still native


def test_a_latency_in_the_order_is_refused_before_anything_is_built(tmp_path):
    from orchestrator.config import ConfigError
    from orchestrator.export import export

    cfg = load(EXPERIMENT_A, overrides=["components.contact_qp.latency=0.02"])
    with pytest.raises(ConfigError, match="native chain has no latency \\(contact_qp\\)"):
        export(cfg, "osp", tmp_path / "osp", build_dir=tmp_path / "b", native=True)
    assert not (tmp_path / "osp").exists() and not (tmp_path / "b").exists()
