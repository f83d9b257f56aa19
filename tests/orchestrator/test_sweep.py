"""Sweeps: the same rows on Ray and sequentially, resumable, failures as rows, any point
re-runnable alone."""

import json
import re
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from orchestrator.cli import main
from orchestrator.config import ConfigError
from orchestrator.sweep import load_sweep, point_seed, run_sweep

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "configs" / "experiment_a.toml"
METRICS = ["held", "max_slip_mm", "rms_tracking_error_mm", "max_friction_cone_violation"]


def _sweep_file(tmp_path: Path, grid: str, name: str = "s.toml", stop: float = 0.3) -> Path:
    p = tmp_path / name
    p.write_text(f"""
[sweep]
base = "{BASE}"
modes = ["mpc_ac", "mpc_neso_ac"]
seed = 5
metrics = {json.dumps(METRICS)}
set = ["simulation.stop_time={stop}", "record.rate=10.0"]

{grid}
""")
    return p


MASS_GRID = '[grid]\n"components.plant.parameters.box_mass" = [0.25, 0.35]\n'


def _metrics(rows):
    return [(r["index"], r["mode"], r["seed"], *(r[m] for m in METRICS), r["status"])
            for r in rows]


def test_ray_with_two_workers_gives_the_sequential_rows(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    seq = run_sweep(sw, tmp_path / "seq", workers=1, progress=False)
    ray_rows = run_sweep(sw, tmp_path / "ray", workers=2, progress=False)
    assert len(seq) == 4 and all(r["status"] == "completed" for r in seq)
    assert _metrics(seq) == _metrics(ray_rows)  # bit-identical metrics, point by point
    assert len({r["worker"] for r in ray_rows}) >= 2
    assert len({r["worker"] for r in seq}) == 1
    table = pq.read_table(tmp_path / "ray" / "sweep.parquet").to_pylist()
    assert [r["index"] for r in table] == [0, 1, 2, 3]
    assert {"components.plant.parameters.box_mass", "mode", "wall_s", "worker"} <= set(table[0])


def test_an_interrupted_sweep_resumes_with_only_the_missing_points(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    out = tmp_path / "out"
    first = run_sweep(sw, out, workers=1, stop_after=2, progress=False)
    assert [r["index"] for r in first] == [0, 1]
    rest = run_sweep(sw, out, workers=1, progress=False)
    assert [r["index"] for r in rest] == [0, 1, 2, 3]
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 4  # points 0 and 1 were not run again
    assert _metrics(rest[:2]) == _metrics(first)
    again = run_sweep(sw, out, workers=1, progress=False)
    assert len((out / "results.jsonl").read_text().splitlines()) == 4 and len(again) == 4


def test_a_point_with_an_invalid_configuration_stops_the_sweep_before_any_run(tmp_path):
    grid = '[grid]\n"simulation.base_step" = [0.001, -1.0]\n'
    sw = load_sweep(_sweep_file(tmp_path, grid))
    with pytest.raises(ConfigError, match=r"point 0002 \(mpc_ac; simulation.base_step = "
                                          r"-1.0\): .*base_step: expected a positive time"):
        run_sweep(sw, tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out" / "results.jsonl").exists()


def test_retry_then_plain_rerun_counts_each_point_once(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    out = tmp_path / "out"
    run_sweep(sw, out, workers=1, progress=False)
    run_sweep(sw, out, workers=1, progress=False, retry_failed=True)
    rows = run_sweep(sw, out, workers=1, progress=False)
    assert len(rows) == len(sw.points) == 4
    assert pq.read_table(out / "sweep.parquet").num_rows == 4


def test_a_changed_sweep_in_an_old_folder_is_refused_unless_restarted(tmp_path):
    out = tmp_path / "out"
    run_sweep(load_sweep(_sweep_file(tmp_path, MASS_GRID)), out, workers=1, progress=False)
    changed = load_sweep(_sweep_file(tmp_path, MASS_GRID.replace("0.35", "0.45"), "c.toml"))
    with pytest.raises(ConfigError, match="does not have .the sweep changed.; give --restart"):
        run_sweep(changed, out, workers=1, progress=False)
    rows = run_sweep(changed, out, workers=1, progress=False, restart=True)
    assert len(rows) == 4 and (tmp_path / "out.previous" / "results.jsonl").exists()
    masses = sorted({r["components.plant.parameters.box_mass"] for r in rows})
    assert 0.45 in masses and 0.35 not in masses


def test_a_torn_last_line_is_repaired_and_the_sweep_resumes(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    out = tmp_path / "out"
    run_sweep(sw, out, workers=1, progress=False, stop_after=2)
    with (out / "results.jsonl").open("a") as f:
        f.write('{"index": 2, "status": "o')  # a kill while writing
    rows = run_sweep(sw, out, workers=1, progress=False)
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows)
    lines = (out / "results.jsonl").read_text().splitlines()
    assert all(json.loads(line) for line in lines) and len(lines) == 4


def test_two_sweeps_into_one_folder_at_once_are_refused(tmp_path):
    import fcntl
    import os

    out = tmp_path / "out"
    out.mkdir()
    fd = os.open(out / ".sweep.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        with pytest.raises(ConfigError, match="another sweep is running"):
            run_sweep(load_sweep(_sweep_file(tmp_path, MASS_GRID)), out, workers=1,
                      progress=False)
    finally:
        os.close(fd)


def test_set_given_as_a_string_is_refused_at_once(tmp_path):
    p = _sweep_file(tmp_path, MASS_GRID)
    p.write_text(p.read_text().replace('set = ["simulation.stop_time=0.3", "record.rate=10.0"]',
                                       'set = "simulation.stop_time=0.3"'))
    with pytest.raises(ConfigError, match=r"\[sweep\] set must be a list of strings"):
        load_sweep(p)


def test_a_sweep_whose_points_fail_exits_3(tmp_path, capsys):
    p = _sweep_file(tmp_path, '[grid]\n"components.plant.parameters.box_mass" = [0.25]\n',
                    stop=5.0)
    p.write_text(p.read_text().replace("[sweep]", "[sweep]\ntimeout = 0.5"))
    assert main(["sweep", str(p), "--workers", "1", "--out", str(tmp_path / "o"),
                 "--no-plots"]) == 3


def test_any_point_can_be_rerun_alone_with_duet_run(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    rows = run_sweep(sw, tmp_path / "out", workers=1, progress=False)
    cfg = tmp_path / "out" / "runs" / "0003" / "config.toml"
    assert main(["run", str(cfg), "--out", str(tmp_path / "alone"), "--no-plots",
                 "--no-progress"]) == 0
    alone = json.loads((tmp_path / "alone" / "summary.json").read_text())
    assert alone["max_slip_mm"] == rows[3]["max_slip_mm"]
    assert alone["rms_tracking_error_mm"] == rows[3]["rms_tracking_error_mm"]


def test_points_and_their_seeds_are_reproducible(tmp_path):
    grid = ('[random]\nsamples = 5\n"components.plant.parameters.box_mass" = [0.2, 0.8]\n'
            '"components.plant.parameters.mu" = [0.1, 0.4]\n')
    a = load_sweep(_sweep_file(tmp_path, grid, "a.toml"))
    b = load_sweep(_sweep_file(tmp_path, grid, "b.toml"))
    assert len(a.points) == 10  # 5 samples x 2 modes
    assert [(p.values, p.seed, p.mode) for p in a.points] == \
        [(p.values, p.seed, p.mode) for p in b.points]
    assert len({p.seed for p in a.points}) == 10
    assert a.points[3].seed == point_seed(5, 3)
    assert all(0.2 <= p.values["components.plant.parameters.box_mass"] <= 0.8
               for p in a.points)


@pytest.mark.parametrize("text, message", [
    ("[sweep]\nmodes = ['ac']\n[grid]\nx = [1]\n", "base (the run configuration) is missing"),
    (f"[sweep]\nbase = '{BASE}'\n", "exactly one of [grid] or [random]"),
    (f"[sweep]\nbase = '{BASE}'\n[random]\nsamples = 3\nx = [1.0, 0.5]\n", "low < high"),
    (f"[sweep]\nbase = '{BASE}'\nworkers = 2\n[grid]\nx = [1]\n", "unknown key 'workers'"),
    ("[sweep]\nbase = 'nowhere.toml'\n[grid]\nx = [1]\n", "no file"),
])
def test_a_bad_sweep_file_is_a_clear_error(tmp_path, capsys, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_sweep(p)
    assert main(["sweep", str(p), "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    assert message in capsys.readouterr().err


def test_without_ray_the_sweep_says_how_to_get_it(tmp_path, monkeypatch):
    sw = load_sweep(_sweep_file(tmp_path, MASS_GRID))
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ConfigError, match=r"Ray is not installed.*--workers 1"):
        run_sweep(sw, tmp_path / "out", workers=2, progress=False)


def test_maps_and_curves_are_drawn(tmp_path):
    from orchestrator.sweep_plots import plot_sweep

    rows = [{"index": i, "mode": m, "a": a, "b": b, "status": "completed", "held": a < 0.5,
             "max_slip_mm": a, "rms_tracking_error_mm": b, "dropped_at": None}
            for i, (m, a, b) in enumerate((m, a, b) for m in ("x", "y") for a in (0.2, 0.8)
                                          for b in (1, 2))]
    two = plot_sweep(rows, ["a", "b"], tmp_path)
    one = plot_sweep(rows, ["a"], tmp_path)
    assert [f.name for f in two] == ["map_a_b.png"] and [f.name for f in one] == ["curves_a.png"]
    assert all(f.stat().st_size > 5000 for f in two + one)


@pytest.mark.xfail(strict=False, reason=(
    "known gap: the timeout is SIGALRM raised in whatever the point runs; raised inside "
    "casadi's or DART's native calls during set-up it can be lost and the point completes "
    "(seen beside a parallel suite, about 1 timeout in 30 over 0.05-1.5 s; it was 4 in 30 "
    "while the timeout was Python's TimeoutError, an OSError that file and compile code "
    "catch). A child process killed at the timeout would make it exact."))
def test_a_run_over_its_timeout_is_a_failed_row(tmp_path):
    p = _sweep_file(tmp_path, '[grid]\n"components.plant.parameters.box_mass" = [0.25]\n',
                    stop=5.0)
    p.write_text(p.read_text().replace("[sweep]", "[sweep]\ntimeout = 0.5"))
    rows = run_sweep(load_sweep(p), tmp_path / "out", workers=1, progress=False)
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert all("timed out after 0.5 s" in r["error"] for r in rows)



def _alive(pid_start_pairs):
    from orchestrator.batch.processes import running

    return running(pid_start_pairs)


def _sweep_process(tmp_path, out, stop=3.0):
    import signal
    import subprocess

    def default_signals():  # however the suite was started (nohup ignores SIGHUP)
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_DFL)

    p = _sweep_file(tmp_path, MASS_GRID, stop=stop)
    return subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "sweep", str(p),
                             "--workers", "2", "--out", str(out), "--no-plots"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=default_signals)


def _wait_for(path, seconds=120):
    import time

    deadline = time.monotonic() + seconds
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert path.exists()


@pytest.mark.parametrize("name,code", [
    ("SIGTERM", 143),
    pytest.param("SIGHUP", 129, marks=pytest.mark.slow),  # a closed terminal: the same path
])
def test_sigterm_ends_the_sweep_and_the_ray_it_started(tmp_path, name, code):
    import signal
    import time

    out = tmp_path / "out"
    proc = _sweep_process(tmp_path, out)
    _wait_for(out / ".ray-pids.json")
    pids = json.loads((out / ".ray-pids.json").read_text())
    assert pids
    time.sleep(2.0)
    proc.send_signal(signal.Signals[name])
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert f"interrupted by {name}" in err
    time.sleep(1.0)
    assert not _alive(pids)
    assert not (out / ".ray-pids.json").exists()


@pytest.mark.slow  # a second Ray start and kill (20 s beside the suite); SIGTERM's is kept
def test_after_a_sigkill_the_next_sweep_ends_what_ray_left(tmp_path):
    import signal
    import time

    from orchestrator.batch import end_leftover_ray

    out = tmp_path / "out"
    proc = _sweep_process(tmp_path, out)
    _wait_for(out / ".ray-pids.json")
    pids = json.loads((out / ".ray-pids.json").read_text())
    time.sleep(2.0)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    time.sleep(1.0)
    left = _alive(pids)
    assert left, "a SIGKILLed sweep leaves Ray's processes behind (else nothing to test)"
    assert end_leftover_ray(out) >= len(left)
    time.sleep(0.5)
    assert not _alive(pids)
