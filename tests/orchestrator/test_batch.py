"""Batches (orchestrator.batch): the process pool gives the rows a run in this process gives,
a job's row follows the one format, and what a killed batch left is found and ended."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator import batch
from orchestrator.batch import processes
from orchestrator.sweep import load_sweep, run_sweep

from .test_sweep import MASS_GRID, _metrics, _sweep_file

ROOT = Path(__file__).resolve().parents[2]
EXP_A = ROOT / "configs" / "experiment_a.toml"
SHORT = ("simulation.stop_time=0.1", "record.rate=10.0")


def test_a_sweep_on_the_pool_gives_the_rows_of_one_run_after_the_other(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    here = run_sweep(sw, tmp_path / "here", workers=1, progress=False)
    pool = run_sweep(sw, tmp_path / "pool", workers=2, progress=False, backend="pool")
    assert len(here) == 4 and all(r["status"] == "completed" for r in here)
    assert _metrics(pool) == _metrics(here)  # bit-identical metrics, point by point
    assert len({r["worker"] for r in pool}) >= 2 and len({r["worker"] for r in here}) == 1
    assert [list(r) for r in pool] == [list(r) for r in here]  # the same columns, in order


def _job(tmp_path, name, config=EXP_A, **kw):
    return batch.Job(str(config), "ac", SHORT, str(tmp_path / name),
                     {"name": name, "worker": ""}, **kw)


def test_a_job_row_is_its_fields_then_worker_status_error_and_wall_time(tmp_path):
    row = batch.run_job(_job(tmp_path, "a"))
    assert list(row) == ["name", "worker", "status", "error", "wall_s"]
    assert row["status"] == "completed" and row["error"] == ""
    assert row["worker"] == f"{os.uname().nodename}:{os.getpid()}"
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["status"] == "completed"  # the run's own record agrees


def test_a_run_that_ends_otherwise_than_expected_is_a_failed_row(tmp_path):
    row = batch.run_job(_job(tmp_path, "b", expect="failed"))
    assert row["status"] == "failed"
    assert row["error"] == "the run ended completed, where failed was expected"


def test_a_job_that_cannot_start_is_a_failed_row_with_its_traceback(tmp_path):
    row = batch.run_job(_job(tmp_path, "c", config=tmp_path / "nowhere.toml"))
    assert row["status"] == "failed" and row["error"].startswith("ConfigError: ")
    assert list(row) == ["name", "worker", "status", "error", "traceback", "wall_s"]


def test_what_a_job_reads_of_its_run_is_in_its_row(tmp_path):
    from functools import partial

    from orchestrator.sweep import read_metrics

    row = batch.run_job(_job(tmp_path, "d", read=partial(read_metrics, ("held", "mode"))))
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert row["held"] == summary["held"] and row["mode"] == summary["mode"] == "ac"


def test_the_progress_display_counts_the_runs(tmp_path, monkeypatch):
    import io

    import orchestrator.progress as progress

    monkeypatch.setattr(progress, "EVERY", 0.0)
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    rows = []
    jobs = [_job(tmp_path, "e"), _job(tmp_path, "f", expect="failed")]
    batch.run_batch(jobs, batch.Local(1), rows.append, "duet test")
    assert [r["status"] for r in rows] == ["completed", "failed"]
    assert stream.getvalue().splitlines() == [
        "duet test: 50 % (1 of 2 runs), failed=0 last=e",
        "duet test: 100 % (2 of 2 runs), failed=1 last=f"]


def _state(pid: int) -> str | None:
    """The process's state letter from Linux's /proc (None: gone), read independently of
    psutil."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def _children_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True).stdout
    return [int(x) for x in out.split()]


def test_a_recorded_process_and_what_it_started_are_ended(tmp_path):
    parent = subprocess.Popen(["sh", "-c", "sleep 60 & wait"])
    try:
        deadline = time.monotonic() + 10
        while not _children_of(parent.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        kids = _children_of(parent.pid)
        assert kids and processes.descendants([parent.pid]) == kids
        records = processes.record([parent.pid])
        moved = [[parent.pid, records[0][1] - 100.0]]  # another process once had this number
        assert processes.end(moved) == 0 and parent.poll() is None
        assert processes.end(records) == 2
        assert parent.wait(10) == -signal.SIGKILL
        deadline = time.monotonic() + 10
        while _state(kids[0]) not in (None, "Z") and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _state(kids[0]) in (None, "Z")  # killed (a zombie until init reaps it)
        assert processes.running(records) == []
    finally:
        if parent.poll() is None:
            parent.kill()


def test_without_ray_the_ray_backend_says_so(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(batch.Unavailable, match="Ray is not installed"):
        list(batch.Ray(2, state_dir=tmp_path).rows([_job(tmp_path, "g")]))
    assert not (tmp_path / "g").exists()  # nothing ran



def test_duet_sweep_backend_pool_runs_on_local_processes(tmp_path, capsys):
    from orchestrator.cli import main

    p = _sweep_file(tmp_path, MASS_GRID)
    out = tmp_path / "o"
    assert main(["sweep", str(p), "--workers", "2", "--backend", "pool", "--out", str(out),
                 "--no-plots"]) == 0
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows)
    assert len({r["worker"] for r in rows}) >= 2  # two processes, not this one
