"""Nothing a run computed is lost: kills, signals, failing components, occupied folders."""

import fcntl
import json
import os
import signal
import subprocess
import sys
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from orchestrator.config import load
from orchestrator.recorder import read_recording
from orchestrator.run import run
from orchestrator.run_folder import FolderError

from .test_config import EXP_A, ROOT

SHORT = ["simulation.stop_time=0.3", "scenario.events=[]"]


def _duet(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "orchestrator.cli", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@pytest.fixture(scope="module")
def complete(tmp_path_factory):
    """Experiment A for 6 s, run to its end: the recording the partial ones must prefix."""
    out = tmp_path_factory.mktemp("complete")
    p = _duet("run", str(EXP_A), "--set", "simulation.stop_time=6", "--out", str(out),
              "--no-progress", "--no-plots")
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    return pq.read_table(out / "signals.parquet")


def _kill_after_rows(out, sig, rows=150):
    """Start experiment A, wait until ``rows`` rows are on disk, send ``sig``."""
    p = _duet("run", str(EXP_A), "--set", "simulation.stop_time=6", "--out", str(out),
              "--no-progress", "--no-plots")
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        stream = out / "signals.arrows"
        if stream.exists():
            try:
                if read_recording(out).num_rows >= rows:
                    break
            except (pa.ArrowInvalid, OSError):
                pass
        time.sleep(0.2)
    p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    return p.returncode, err


@pytest.mark.parametrize("sig, code", [(signal.SIGKILL, -9), (signal.SIGTERM, 143),
                                       (signal.SIGINT, 130)], ids=["kill", "term", "int"])
def test_a_killed_or_interrupted_run_keeps_a_readable_prefix(complete, tmp_path, sig, code):
    out = tmp_path / "run"
    rc, err = _kill_after_rows(out, sig)
    assert rc == code, err
    part = read_recording(out)
    assert part.num_rows >= 150
    assert part.equals(complete.slice(0, part.num_rows))  # bit for bit
    if sig == signal.SIGKILL:
        # the stream as it is, read by pyarrow alone
        assert pa.ipc.open_stream(out / "signals.arrows").read_all().num_rows == part.num_rows
        # and some of its columns (what duet plot reads of a run that did not finish)
        few = read_recording(out, ["plant.slip_l", "plant.box_pos"])
        assert few.column_names == ["time", "plant.box_pos[1]", "plant.box_pos[2]",
                                    "plant.box_pos[3]", "plant.slip_l"]
        assert few.equals(part.select(few.column_names))
        return
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert s["signal"] == sig.name
    assert 0 < s["time_reached_s"] < 6
    assert (out / "signals.parquet").exists() and not (out / "signals.arrows").exists()
    assert "Traceback" not in err and err.strip().count("\n") == 0, err


def test_a_failing_component_ends_the_run_as_failed_with_what_ran_on_disk(tmp_path,
                                                                          monkeypatch):
    from fmu.components.observer import ObserverComponent

    step = ObserverComponent.do_step

    def failing(self, t, h):
        if t >= 0.2:
            raise ValueError("sensor fusion lost")
        step(self, t, h)

    monkeypatch.setattr(ObserverComponent, "do_step", failing)
    cfg = load(EXP_A, None, ["simulation.stop_time=1.0", "record.rate=100.0"])
    s = run(cfg, tmp_path / "run", progress=False)
    assert s["status"] == "failed"
    assert "'observer'" in s["error"] and "sensor fusion lost" in s["error"]
    assert "0.2" in s["error"] and s["time_reached_s"] == pytest.approx(0.2)
    t = pq.read_table(tmp_path / "run" / "signals.parquet")
    assert t.num_rows == 21 and t.column("time").to_pylist()[-1] == pytest.approx(0.2)
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["status"] == "failed"


def test_a_folder_that_holds_a_run_is_refused_without_overwrite(tmp_path):
    out = tmp_path / "run"
    first = run(load(EXP_A, None, SHORT), out, progress=False)
    before = (out / "summary.json").read_bytes()
    with pytest.raises(FolderError, match="holds a run already"):
        run(load(EXP_A, None, SHORT), out, progress=False)
    assert (out / "summary.json").read_bytes() == before
    assert first["status"] == "completed"
    again = run(load(EXP_A, None, SHORT + ["simulation.seed=7"]), out, progress=False,
                overwrite=True)
    assert again["status"] == "completed"
    assert not (tmp_path / "run.previous").exists()
    assert "seed = 7" in (out / "config.toml").read_text()


def test_an_overwriting_run_that_fails_puts_the_old_one_back(tmp_path, monkeypatch):
    from fmu.components.observer import ObserverComponent

    out = tmp_path / "run"
    run(load(EXP_A, None, SHORT), out, progress=False)
    before = (out / "summary.json").read_bytes()

    def failing(self, t, h):
        raise ValueError("broken")

    monkeypatch.setattr(ObserverComponent, "do_step", failing)
    s = run(load(EXP_A, None, SHORT), out, progress=False, overwrite=True)
    assert s["status"] == "failed"
    assert (out / "summary.json").read_bytes() == before  # the old run is back
    kept = tmp_path / "run.unfinished"
    assert json.loads((kept / "summary.json").read_text())["status"] == "failed"


def test_two_runs_into_one_folder_at_once_are_refused(tmp_path):
    out = tmp_path / "run"
    lock = os.open(tmp_path / ".run.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(lock, fcntl.LOCK_EX)  # as a run in another process holds it
    try:
        with pytest.raises(FolderError, match="another run is writing into it"):
            run(load(EXP_A, None, SHORT), out, progress=False)
    finally:
        os.close(lock)
    assert not (out / "config.toml").exists()
    assert run(load(EXP_A, None, SHORT), out, progress=False)["status"] == "completed"


def test_the_cli_exit_codes(tmp_path):
    out = tmp_path / "run"
    p = _duet("run", str(EXP_A), *sum((["--set", s] for s in SHORT), []), "--out", str(out),
              "--no-progress", "--no-plots")
    p.communicate(timeout=300)
    assert p.returncode == 0
    p = _duet("run", str(EXP_A), *sum((["--set", s] for s in SHORT), []), "--out", str(out),
              "--no-progress", "--no-plots")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2 and "holds a run already" in err and err.count("\n") == 1


@pytest.mark.parametrize("args", [
    ["run", str(EXP_A), "--out", "{file}"],
    ["run", str(EXP_A), "--out", "{file}/below"],
    ["export", str(EXP_A), "--format", "osp", "--out", "{file}"],
    ["build-fmus", "--fmi", "2", "--kind", "reference", "--out", "{file}"],
], ids=["run-onto-file", "run-below-file", "export-onto-file", "build-onto-file"])
def test_an_output_that_is_a_file_is_one_line_and_exit_2(tmp_path, args):
    f = tmp_path / "a_file"
    f.write_text("mine")
    p = _duet(*[a.format(file=f) for a in args])
    _, err = p.communicate(timeout=300)
    assert p.returncode == 2, err
    assert err.count("\n") == 1 and str(f) in err and "Traceback" not in err
    assert f.read_text() == "mine"


def test_an_injected_component_fault_ends_the_run_as_failed_naming_it(tmp_path):
    """{type = "component_fault", component, start}: exit 3, the component and the time in
    one line, summary failed, the signals up to then on disk."""
    out = tmp_path / "run"
    fault = 'scenario.events=[{type = "component_fault", component = "mpc", start = 0.25}]'
    p = _duet("run", str(EXP_A), "--set", fault, "--set", "simulation.stop_time=1.0",
              "--set", "record.rate=100.0", "--out", str(out), "--no-progress", "--no-plots")
    _, err = p.communicate(timeout=300)
    assert p.returncode == 3, err
    assert err.count("\n") == 1 and "'mpc'" in err and "component_fault" in err, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and s["time_reached_s"] == pytest.approx(0.3)
    assert "t = 0.3 s" in s["error"]  # the MPC's first step at or after 0.25 s
    assert pq.read_table(out / "signals.parquet").num_rows == 31


@pytest.mark.parametrize("event, match", [
    ('{type = "component_fault", component = "mcp", start = 1.0}', "component 'mcp'"),
    ('{type = "component_fault", component = "mpc"}', "start is missing"),
    ('{type = "component_fault", component = "mpc", start = -1.0}', "start"),
    ('{type = "component_fault", component = "mpc", start = 1.0, when = 2}', "'when'"),
])
def test_a_bad_component_fault_is_named(event, match):
    from orchestrator.config import ConfigError

    with pytest.raises(ConfigError, match=match):
        load(EXP_A, None, [f"scenario.events=[{event}]"])


def test_an_export_cannot_say_an_injected_fault():
    from orchestrator.export import dropped_features

    fault = 'scenario.events=[{type = "component_fault", component = "mpc", start = 1.0}]'
    notes = dropped_features(load(EXP_A, None, [fault]))
    assert any("component_fault" in n and "'mpc'" in n for n in notes)


def test_a_box_dropped_at_the_first_tick_is_a_result(tmp_path):
    out = tmp_path / "run"
    p = _duet("run", str(EXP_A), "--set", "components.plant.parameters.drop_slip=1e-9",
              "--set", "simulation.stop_time=0.2", "--out", str(out), "--no-progress",
              "--no-plots")
    o, err = p.communicate(timeout=300)
    assert p.returncode == 0 and "Traceback" not in err, err
    assert "DROPPED at 0.001 s" in o
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed" and s["rms_tracking_error_mm"] is None
