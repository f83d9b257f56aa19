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
