"""Experiment A with the native reference, observer and admittance FMUs and the rest
in-process gives the in-process run's outcome over 1.5 s (squeeze, lift, half a second of
transport): held in both, the same drop status, the max slip within 0.1 mm. Observed: the
signals bit-equal to the in-process run's, FMI 2 and 3."""

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fmu.native.catalog import build_native_fmus
from orchestrator.config import load
from orchestrator.run import run

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENT_A = ROOT / "configs" / "experiment_a.toml"
STOP = "simulation.stop_time=1.5"
KINDS = ("reference", "observer", "admittance")


def _signals(folder: Path) -> dict[str, np.ndarray]:
    t = pq.read_table(folder / "signals.parquet")
    return {c: t[c].to_numpy() for c in t.column_names}


@pytest.fixture(scope="module")
def in_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("inproc")
    return run(load(EXPERIMENT_A, overrides=[STOP]), out, progress=False), _signals(out)


@pytest.mark.parametrize("version", [2, 3])
def test_experiment_a_runs_with_the_native_fmus(in_process, tmp_path, version):
    fmus = tmp_path / "fmus"
    build_native_fmus(version, fmus, kinds=KINDS, log=lambda _m: None)
    cfg = load(EXPERIMENT_A, overrides=[STOP], fmu_dir=fmus)
    comps = cfg.data["components"]
    assert sorted(n for n, c in comps.items() if "fmu" in c) == sorted(KINDS)
    summary = run(cfg, tmp_path / "run", progress=False)
    want, ref = in_process
    got = _signals(tmp_path / "run")
    assert summary["status"] == want["status"] == "completed"
    assert summary["held"] and want["held"]
    assert summary["dropped_at"] == want["dropped_at"]
    assert abs(summary["max_slip_mm"] - want["max_slip_mm"]) <= 0.1
    assert list(got) == list(ref) and len(got["time"]) == 151
    box = [c for c in ref if c.startswith("plant.box_pos")]
    assert max(np.max(np.abs(got[c] - ref[c])) for c in box) <= 1e-6


def test_the_native_fmus_take_the_scene_and_a_wrong_base_is_reported(tmp_path):
    """[scene] reaches the native admittance and contact QP as their placement parameters:
    with pitched bases their run equals the in-process one; a base the contact QP's own
    parameters give shows under model_mismatch, read from the FMU's parameters."""
    fmus = tmp_path / "fmus"
    build_native_fmus(2, fmus, kinds=("admittance", "contact_qp"), log=lambda _m: None)
    over = [STOP, "scene.base_pitch=0.15", "components.contact_qp.parameters.base_x=0.005"]
    want = run(load(EXPERIMENT_A, overrides=over), tmp_path / "inproc", progress=False)
    cfg = load(EXPERIMENT_A, overrides=over, fmu_dir=fmus)
    assert sorted(n for n, c in cfg.data["components"].items() if "fmu" in c) == [
        "admittance", "contact_qp"]
    got = run(cfg, tmp_path / "native", progress=False)
    ref, sig = _signals(tmp_path / "inproc"), _signals(tmp_path / "native")
    box = [c for c in ref if c.startswith("plant.box_pos")]
    assert got["held"] and want["held"]
    assert max(np.max(np.abs(sig[c] - ref[c])) for c in box) <= 1e-6
    scene = {"base_offset": 0.40, "base_x": 0.0, "base_z": 0.10, "base_pitch": 0.15}
    expected = {"arm_bases": {"plant": scene, "controller": {
        "contact_qp": {**scene, "base_x": 0.005}}}}
    assert got["model_mismatch"] == want["model_mismatch"] == expected
