"""The run-folder mechanism's parts a sweep uses too: the lock, which the kernel gives up
with its holder however it ends, and a sweep folder's restart."""

import signal
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.run_folder import FolderError, Lock, SweepFolder

ROOT = Path(__file__).resolve().parents[2]


def _holder(path: Path) -> subprocess.Popen:
    """A process that holds the lock on ``path`` until it is killed."""
    p = subprocess.Popen([sys.executable, "-c", f"""
import sys, time
from pathlib import Path
from orchestrator.run_folder import Lock
Lock(Path({str(path)!r})).take("busy")
print("held", flush=True)
time.sleep(600)
"""], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    return p


def test_a_lock_is_refused_while_held_and_free_once_its_holder_is_killed(tmp_path):
    path = tmp_path / ".x.lock"
    holder = _holder(path)
    try:
        with pytest.raises(FolderError, match="^someone else$"):
            Lock(path).take("someone else")
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    lock = Lock(path)
    lock.take("busy")  # no stale lock left by the killed holder
    lock.release()


def test_a_second_sweep_into_a_folder_is_refused(tmp_path):
    with SweepFolder(tmp_path / "out"), pytest.raises(FolderError,
                                                      match="another sweep is running"):
        with SweepFolder(tmp_path / "out"):
            pass
    with SweepFolder(tmp_path / "out"):  # and taken again once the first has ended
        pass


def test_a_restart_sets_the_old_sweep_aside_and_keeps_the_folder_locked(tmp_path):
    out, aside = tmp_path / "out", tmp_path / "out.previous"
    aside.mkdir()
    (aside / "older.txt").write_text("from two sweeps ago")
    with SweepFolder(out) as folder:
        (out / "results.jsonl").write_text("{}\n")
        folder.restart()
        assert sorted(p.name for p in out.iterdir()) == [".sweep.lock"]
        assert (aside / "results.jsonl").read_text() == "{}\n"
        assert not (aside / "older.txt").exists()  # the older one is replaced
        with pytest.raises(FolderError, match="another sweep is running"):
            SweepFolder(out).__enter__()


def test_a_file_in_the_way_is_named(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(FolderError, match="cannot be the sweep's folder.*a file is in the way"):
        SweepFolder(tmp_path / "f").__enter__()
