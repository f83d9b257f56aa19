"""No command deletes or overwrites what a user made, and every run that a Python process can
end leaves summary.json with its status (issue 27, "Data a user made is lost").

The data-loss cases go through the CLI as subprocesses; after each, every file the user had
is still there, byte for byte."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orchestrator.config import load
from orchestrator.plots import plot_run
from orchestrator.recorder import read_recording
from orchestrator.reproduce.report_folder import MARKER as REPORT_MARKER
from orchestrator.reproduce.report_folder import ReportFolderError, claim
from orchestrator.run import run
from orchestrator.run_folder import DUET_FILES, MARKER

from .test_config import EXP_A, ROOT

SHORT = ["simulation.stop_time=0.3", "scenario.events=[]"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _default_signals():
    """In the child: SIGINT, SIGTERM and SIGHUP at their defaults, however the suite was
    started (under ``nohup`` SIGHUP arrives ignored, and Duet keeps an ignored signal
    ignored, as it should)."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _duet(*args, cwd=ROOT, **kw):
    return subprocess.Popen([sys.executable, "-m", "orchestrator.cli", *args], cwd=cwd, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_signals, **kw)


def _files(root: Path) -> dict:
    """Every file below ``root`` (relative path -> bytes)."""
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def a_run(tmp_path_factory):
    """A short run of experiment A with its plots: a run folder as Duet makes it."""
    out = tmp_path_factory.mktemp("a_run") / "run"
    run(load(EXP_A, None, SHORT), out, progress=False)
    plot_run(out)
    return out


def test_the_run_folder_knows_every_name_a_run_and_its_plots_write(a_run):
    """What a run may replace is what Duet writes; a new figure must be listed there."""
    names = {p.name for p in a_run.iterdir()}
    assert MARKER in names and "index.html" in names and "position.png" in names
    assert names <= DUET_FILES, names - DUET_FILES


# -- the data-loss table: (setup(tmp, a_run) -> (cwd, args), exit code, what the line names)

def _user_site(tmp, _):
    """A folder of the user's own, with files named as a run's plots."""
    d = tmp / "site"
    d.mkdir()
    (d / "index.html").write_text("<p>my page</p>")
    (d / "position.png").write_bytes(b"\x89PNG my own figure")
    return d


def _killed_overwrite(tmp, a_run):
    """The user's run, then an --overwrite run into it killed with SIGKILL: the user's run
    is at NAME.previous, NAME holds the killed run's partial recording."""
    out = tmp / "run"
    shutil.copytree(a_run, out)
    p = _duet("run", str(EXP_A), "--set", "simulation.stop_time=6", "--out", str(out),
              "--overwrite", "--no-progress", "--no-plots")
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (out / "signals.arrows").exists():
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=60)
    assert (tmp / "run.previous" / "summary.json").exists() and (out / MARKER).exists()
    return out


def _run_with_notes(tmp, a_run):
    out = tmp / "run"
    shutil.copytree(a_run, out)
    (out / "notes.txt").write_text("what I saw in this run")
    return out


def _report_like(tmp, _):
    """A folder holding runs/ and figures/ of the user's (e.g. a checkout's runs)."""
    d = tmp / "work"
    (d / "runs" / "mine").mkdir(parents=True)
    (d / "runs" / "mine" / "summary.json").write_text('{"status": "completed"}')
    (d / "figures").mkdir()
    (d / "figures" / "slip_A.png").write_bytes(b"my figure")
    return d


def _checkout(tmp, _):
    d = _report_like(tmp, _)
    (d / "README.md").write_text("# my project")
    return d


RUN = ["run", str(EXP_A), *sum((["--set", s] for s in SHORT), []), "--no-progress"]
DATA_LOSS = [  # id, setup, args ({d}: the folder made), cwd is the folder, exit, named
    ("plots-onto-user-files", _user_site, RUN + ["--out", "{d}"], False, 2,
     "not a Duet run"),
    ("plots-onto-user-files-overwrite", _user_site, RUN + ["--out", "{d}", "--overwrite"],
     False, 2, "not a Duet run"),
    ("overwrite-with-left-over-previous", _killed_overwrite,
     RUN + ["--out", "{d}", "--overwrite"], False, 2, "run.previous"),
    ("overwrite-a-run-with-user-notes", _run_with_notes, RUN + ["--out", "{d}", "--overwrite"],
     False, 2, "notes.txt"),
    ("reproduce-into-user-folder", _report_like, ["reproduce", "--quick", "--out", "{d}"],
     False, 2, "not a report"),
    ("reproduce-out-dot-overwrite", _checkout, ["reproduce", "--quick", "--out", ".",
                                                "--overwrite"], True, 2, "current folder"),
]


@pytest.mark.parametrize("setup, args, in_it, code, named",
                         [c[1:] for c in DATA_LOSS], ids=[c[0] for c in DATA_LOSS])
def test_what_the_user_had_is_kept_byte_for_byte(tmp_path, a_run, setup, args, in_it, code,
                                                 named):
    d = setup(tmp_path, a_run)
    before = _files(tmp_path)
    p = _duet(*[a.format(d=d) for a in args], cwd=d if in_it else ROOT)
    _, err = p.communicate(timeout=300)
    assert p.returncode == code, err
    assert err.count("\n") == 1 and named in err and "Traceback" not in err, err
    after = _files(tmp_path)
    assert {k: after.get(k) for k in before} == before


def test_an_overwriting_run_into_a_run_folder_that_completes_replaces_it(tmp_path, a_run):
    out = tmp_path / "run"
    shutil.copytree(a_run, out)
    s = run(load(EXP_A, None, SHORT + ["simulation.seed=7"]), out, progress=False,
            overwrite=True)
    assert s["status"] == "completed" and "seed = 7" in (out / "config.toml").read_text()
    assert not (tmp_path / "run.previous").exists()
    assert not (out / "index.html").exists()  # the old run's plots went with it


def test_a_failing_overwrite_keeps_an_earlier_unfinished_under_a_new_name(tmp_path, a_run,
                                                                          monkeypatch):
    from fmu.components.observer import ObserverComponent

    out = tmp_path / "run"
    shutil.copytree(a_run, out)
    shutil.copytree(a_run, tmp_path / "run.unfinished")
    before = _files(tmp_path)

    def failing(self, t, h):
        raise ValueError("broken")

    monkeypatch.setattr(ObserverComponent, "do_step", failing)
    assert run(load(EXP_A, None, SHORT), out, progress=False, overwrite=True)["status"] \
        == "failed"
    assert {k: v for k, v in _files(tmp_path).items() if k in before} == before
    kept = json.loads((tmp_path / "run.unfinished-2" / "summary.json").read_text())
    assert kept["status"] == "failed"


def test_a_run_rejected_at_setup_leaves_no_folder_behind(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(Exception, match="mass"):
        run(load(EXP_A, None, SHORT + ["components.plant.parameters.box_mass=-1.0"]), out,
            progress=False)
    assert not out.exists()


def test_a_bug_during_the_run_leaves_a_summary_that_names_it(tmp_path, monkeypatch):
    from orchestrator.run import Judge

    tick = Judge.tick

    def broken(self, n):
        if n == 100:
            raise ZeroDivisionError("a bug")
        tick(self, n)

    monkeypatch.setattr(Judge, "tick", broken)
    out = tmp_path / "run"
    with pytest.raises(ZeroDivisionError):
        run(load(EXP_A, None, SHORT), out, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "ZeroDivisionError: a bug" in s["error"]
    assert s["time_reached_s"] == pytest.approx(0.1)


# -- the reproduction's report folder (claimed in process: what it deletes, what it keeps)

def test_a_second_reproduction_replaces_only_what_the_first_wrote(tmp_path):
    out = tmp_path / "report"
    claim(out, False, ["results.jsonl", "runs/A-ac", "runs/.A-ac.lock", "figures/slip_A.png"])
    (out / "runs" / "A-ac").mkdir(parents=True)
    (out / "runs" / "A-ac" / "summary.json").write_text("{}")
    (out / "runs" / ".A-ac.lock").write_text("")
    (out / "figures").mkdir()
    (out / "figures" / "slip_A.png").write_bytes(b"old figure")
    (out / "results.jsonl").write_text("{}\n")
    (out / "figures" / "mine.png").write_bytes(b"the user's")  # added by the user
    (out / "notes.md").write_text("the user's")
    claim(out, False, ["results.jsonl"])
    assert _files(out) == {REPORT_MARKER: (out / REPORT_MARKER).read_bytes(),
                           "figures/mine.png": b"the user's", "notes.md": b"the user's"}
    assert not (out / "runs").exists()
    assert json.loads((out / REPORT_MARKER).read_text())["entries"] == ["results.jsonl"]


def test_a_reproduction_with_overwrite_keeps_the_folder_as_previous(tmp_path):
    out = _report_like(tmp_path, None)
    before = _files(out)
    with pytest.raises(ReportFolderError, match="not a report"):
        claim(out, False, [])
    claim(out, True, [])
    assert _files(tmp_path / "work.previous") == before
    assert [p.name for p in out.iterdir()] == [REPORT_MARKER]
    _report_like(tmp_path / "again", None)
    (tmp_path / "again" / "work.previous").mkdir()
    with pytest.raises(ReportFolderError, match="work.previous is there already"):
        claim(tmp_path / "again" / "work", True, [])


def test_a_report_marker_cannot_name_paths_outside_its_folder(tmp_path):
    out = tmp_path / "report"
    claim(out, False, [])
    (tmp_path / "precious.txt").write_text("mine")
    (out / REPORT_MARKER).write_text(json.dumps({"entries": ["../precious.txt",
                                                             str(tmp_path / "precious.txt")]}))
    claim(out, False, [])
    assert (tmp_path / "precious.txt").read_text() == "mine"


# -- signals: the status is written whatever arrives, and how soon after another

def _alive_in_group(pgid: int) -> list[int]:
    """The processes (not zombies) in process group ``pgid``."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[2]) == pgid:
            alive.append(int(stat.parent.name))
    return alive


SIGNALS = [  # id, when (rows: recording under way; claimed: components being built),
    # signals 30 ms apart, exit code, the status's signal
    ("int-int", "rows", (signal.SIGINT, signal.SIGINT), 130, "SIGINT"),
    ("term-term", "rows", (signal.SIGTERM, signal.SIGTERM), 143, "SIGTERM"),
    ("hup-int", "rows", (signal.SIGHUP, signal.SIGINT), 129, "SIGHUP"),
    ("term-while-building", "claimed", (signal.SIGTERM, signal.SIGTERM), 143, "SIGTERM"),
]


@pytest.mark.parametrize("when, sigs, code, name", [c[1:] for c in SIGNALS],
                         ids=[c[0] for c in SIGNALS])
def test_every_signal_ends_the_run_with_its_status_written(tmp_path, when, sigs, code, name):
    out = tmp_path / "run"
    p = _duet("run", str(EXP_A), "--set", "simulation.stop_time=6", "--out", str(out),
              "--no-progress", "--no-plots")
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and p.poll() is None:
        if when == "claimed" and (out / MARKER).exists():
            break
        if when == "rows" and (out / "signals.arrows").exists():
            try:
                if read_recording(out).num_rows >= 2:
                    break
            except Exception:  # the stream's first message not yet whole
                pass
        time.sleep(0.01)
    for k, sig in enumerate(sigs):
        if k:
            time.sleep(0.03)
        p.send_signal(sig)
    _, err = p.communicate(timeout=120)
    assert p.returncode == code, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["signal"] == name
    assert f"interrupted by {name}" in err and err.count("\n") == 1, err
    if when == "claimed":
        assert s["time_reached_s"] == 0.0  # noted while building, stopped before tick 1
    else:
        assert 0 < s["time_reached_s"] < 6
        assert read_recording(out).num_rows >= 2


# A reproduction whose first two runs are short (the others as --quick has them), so that
# rows are finished while the workers are busy with the next runs.
_SHORT_FIRST = """
import sys
import orchestrator.reproduce.main as m
from orchestrator.reproduce.transport import Job, jobs

def short_first(quick):
    return [Job(j.experiment, j.mode, j.group, j.label, j.value,
                j.overrides + ("simulation.stop_time=0.3",)) if i < 2 else j
            for i, j in enumerate(jobs(quick))]

m.jobs = short_first
from orchestrator.cli import entry
sys.argv = ["duet", *sys.argv[1:]]
entry()
"""


def test_sigint_stops_a_reproduction_and_its_workers_and_keeps_the_rows(tmp_path):
    from orchestrator.reproduce.transport import jobs

    out = _report_like(tmp_path, None)
    mine = _files(out)
    p = subprocess.Popen([sys.executable, "-c", _SHORT_FIRST, "reproduce", "--quick",
                          "--workers", "2", "--no-progress", "--overwrite", "--out", str(out)],
                         cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True, preexec_fn=_default_signals)
    later = [j.name for j in jobs(True)[2:4]]
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and p.poll() is None:
        rows = (out / "results.jsonl").read_text().splitlines() \
            if (out / "results.jsonl").exists() else []
        if len(rows) >= 2 and any((out / "runs" / n / "signals.arrows").exists()
                                  for n in later):
            break
        time.sleep(0.05)
    assert p.poll() is None, p.communicate()[1]
    assert _alive_in_group(p.pid)[1:], "no worker processes"
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        raise
    deadline = time.monotonic() + 5
    while _alive_in_group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = _alive_in_group(p.pid)
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    assert not left, "processes outlived the reproduction"
    assert p.returncode == 130 and err.count("\n") == 1 and "results.jsonl" in err, err
    kept = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(kept) >= 2 and all(isinstance(r, dict) and r["status"] for r in kept)
    assert {r["name"] for r in kept} >= {j.name for j in jobs(True)[:2]}
    assert _files(tmp_path / "work.previous") == mine  # the user's folder, set aside whole
