"""``duet export --native`` says what it builds while it builds, and writes only into
``--out`` (the compile cache in the source tree aside): a user's build folders are read,
never written."""

import os
import subprocess
import sys

from .test_config import ROOT


def _listing(folder):
    return sorted((str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime_ns)
                  for p in folder.rglob("*") if p.is_file())


def test_a_native_export_writes_only_its_out_folder_and_shows_progress(tmp_path, fmus):
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    (tmp_path / "build" / "fmus").mkdir(parents=True)
    (tmp_path / "build" / "fmus" / "fmi2").symlink_to(fmus[2])  # the Python FMUs, to read
    before = _listing(fmus[2])
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "export",
                           "configs/experiment_a.toml", "--mode", "ac", "--format", "osp",
                           "--native", "--out", "osp"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=900, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    top = sorted(p.name for p in tmp_path.iterdir())
    assert top == ["build", "configs", "osp"]
    assert sorted(p.name for p in (tmp_path / "build").iterdir()) == ["fmus"]
    assert sorted(p.name for p in (tmp_path / "build" / "fmus").iterdir()) == ["fmi2"]
    assert _listing(fmus[2]) == before  # read, not written
    assert {p.name for p in (tmp_path / "osp").iterdir()} == {
        "OspSystemStructure.xml", "plant.fmu", "reference.fmu", "desired.fmu",
        "admittance.fmu"}
    lines = done.stderr.splitlines()
    for kind in ("reference", "admittance"):  # the native ones: a line before and after
        assert any(f"native FMU of {kind}" in ln and ln.endswith("...") for ln in lines)
        assert any(f"native FMU of {kind}" in ln and ": done in" in ln for ln in lines)
