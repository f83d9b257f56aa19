"""A sweep's per-point table (terminal and results.csv), its last progress line printed once,
and metrics that are not a run's figures refused."""

import csv
import io
import json
import os
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from orchestrator.config import ConfigError
from orchestrator.progress import Progress
from orchestrator.sweep import load_sweep

from .test_config import EXP_A, ROOT

METRICS = ["held", "max_slip_mm", "rtf"]
KEY = "components.plant.parameters.box_mass"


def _sweep_file(tmp_path, metrics=METRICS):
    p = tmp_path / "s.toml"
    p.write_text(f"""
[sweep]
base = "{EXP_A}"
modes = ["ac"]
seed = 3
metrics = {json.dumps(metrics)}
set = ["simulation.stop_time=0.1", "record.rate=10.0"]

[grid]
"{KEY}" = [0.25, 0.3]
""")
    return p


def test_a_misspelled_metric_is_refused_naming_it(tmp_path):
    path = _sweep_file(tmp_path, ["held", "max_slpi_mm"])
    with pytest.raises(ConfigError,
                       match=r"metrics: unknown 'max_slpi_mm'; a metric is one of .*max_slip_mm"):
        load_sweep(path)


def test_the_sweep_prints_and_writes_one_row_per_point(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "sweep",
                           str(_sweep_file(tmp_path)), "--workers", "1", "--out", str(out),
                           "--no-plots"], cwd=ROOT, capture_output=True, text=True,
                          timeout=600, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    ref = pq.read_table(out / "sweep.parquet").to_pylist()  # the sweep's own record
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["point", "mode", KEY, "status", *METRICS]
    assert len(rows) == len(ref) == 2
    for row, r in zip(rows, ref, strict=True):
        assert row["point"] == f"{r['index']:04d}" and row["mode"] == r["mode"]
        assert float(row[KEY]) == r[KEY] and row["status"] == r["status"]
        assert float(row["max_slip_mm"]) == r["max_slip_mm"]  # every digit (repr)
        assert row["held"] == str(r["held"])
    lines = done.stdout.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.split()[:3] == ["point", "mode",
                                                                       "box_mass"])
    for i, r in enumerate(ref):
        cells = lines[head + 1 + i].split()
        assert cells[:4] == [f"{r['index']:04d}", "ac", f"{r[KEY]:.4g}", r["status"]]
    assert sum("100 %" in ln for ln in done.stderr.splitlines()) <= 1


def test_the_last_progress_line_is_printed_once(monkeypatch):
    import orchestrator.progress as progress

    monkeypatch.setattr(progress, "EVERY", 0.0)  # every update prints a line
    stream = io.StringIO()
    bar = Progress(2, "duet sweep", "run", stream=stream)
    bar.update(1)
    bar.update(1)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert lines == ["duet sweep: 50 % (1 of 2 runs)", "duet sweep: 100 % (2 of 2 runs)"]
