"""Claiming a run's output folder: one run at a time, and no run destroys another or a
user's files.

* A run folder is one Duet made: it holds the marker ``.duet-run``, written when a run
  claims the folder (a folder from before the marker counts when it holds ``config.toml``
  and a summary or a recording, and nothing Duet does not write).
* A new or empty folder is written in place (a killed run leaves its partial recording).
* A folder that holds anything else is refused, with or without ``overwrite``: a run never
  writes its files (``index.html``, ``position.png``, ...) over a user's.
* A folder that holds a run is refused unless ``overwrite``; then the old run is moved
  aside to ``NAME.previous`` and the new one written in place. If the new run completes,
  the old one is deleted; if it does not, the old one is put back and what the new one
  computed is kept as ``NAME.unfinished`` (``NAME.unfinished-2``, ... when that is taken).
  Refused as well, before anything moves: a run folder holding files Duet does not write
  (they would go with the old run), and a ``NAME.previous`` already there (left by an
  overwriting run that was killed: it is the run from before that one, kept for the user
  to look at or delete).
* Two runs into one folder at once: the second is refused. The lock is ``flock`` on
  ``.NAME.lock`` beside the folder, which the kernel releases when the process ends, so a
  killed run leaves no stale lock.

A sweep's folder (:class:`SweepFolder`) is the other kind: it holds the sweep's results and
one run folder per point, and a sweep into it goes on from what is there. One sweep at a
time (``flock`` on ``OUT/.sweep.lock``), and ``restart`` sets the old sweep aside as
``NAME.previous`` (replacing an older one: a sweep's folder holds only what sweeps wrote).
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

MARKER = ".duet-run"
RUN_FILES = ("summary.json", "config.toml", "signals.parquet", "signals.arrows")
#: every name a run, ``duet plot`` and ``duet replay`` write into a run folder (a new figure
#: of orchestrator/plots.py goes here too; tests/orchestrator/test_user_data.py checks it)
DUET_FILES = frozenset({
    MARKER, ".write-test", *RUN_FILES, "events.json", "timing.json", "fmu.log",
    "signals.csv", "signals.mat", "replay.rrd", "replay.gif", "index.html",
    *(f"{n}.png" for n in ("position", "external_force", "contact_forces", "ft_sensors",
                           "slip", "timing"))})


class FolderError(ValueError):
    """The output folder cannot take this run; the message says why."""


def _target(out: str | Path) -> Path:
    """The folder a run writes: absolute (``.`` has a name, so its lock is ``.NAME.lock``
    beside it) and, when ``out`` is a symbolic link, the folder it points to (the run
    replaces what the link shows; the link stays)."""
    p = Path(os.path.abspath(out))
    try:
        return p.resolve() if p.is_symlink() else p
    except OSError:
        return p  # (a name too long: refused by RunFolder with its reason)


def foreign_files(path: Path) -> list[str]:
    """The names in ``path`` that no Duet run writes, sorted."""
    return sorted(e.name for e in os.scandir(path) if e.name not in DUET_FILES)


def holds_run(path: Path) -> bool:
    """Whether ``path`` is a run folder Duet made (see the module docstring)."""
    if not path.is_dir():
        return False
    if (path / MARKER).exists():
        return True
    return ((path / "config.toml").exists()
            and any((path / f).exists() for f in RUN_FILES if f != "config.toml")
            and not foreign_files(path))


def _names(names: list[str], most: int = 3) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def unused(path: Path, suffix: str) -> Path:
    """``NAME.suffix``, or ``NAME.suffix-2``, ``-3``, ... the first that does not exist."""
    candidate, k = path.with_name(path.name + suffix), 1
    while candidate.exists() or candidate.is_symlink():
        k += 1
        candidate = path.with_name(f"{path.name}{suffix}-{k}")
    return candidate


def previous(path: Path) -> Path:
    """``NAME.previous`` beside ``path``: where an old run or sweep is set aside."""
    return path.with_name(path.name + ".previous")


class Lock:
    """``flock`` on the file ``path`` (made if missing): one holder at a time, released when
    the holder ends, however it ends (the kernel drops it with the process)."""

    def __init__(self, path: Path):
        self.path = path
        self._fd: int | None = None

    def take(self, busy: str) -> None:
        """Hold the lock, or raise FolderError(``busy``) when another process holds it (an
        OSError, from making the file, is the caller's)."""
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.release()
            raise FolderError(busy) from None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None


class RunFolder:
    """Context manager around a run: ``with RunFolder(out, overwrite) as f: ...``; set
    ``f.completed = True`` when the run completed."""

    def __init__(self, out: str | Path, overwrite: bool = False):
        self.path = _target(out)
        self.overwrite = overwrite
        self.completed = False
        self._aside: Path | None = None
        self._lock = Lock(self.path.parent / f".{self.path.name}.lock")
        self._created = False

    def __enter__(self) -> RunFolder:
        p = self.path
        try:
            if p.exists() and not p.is_dir():
                raise FolderError(f"output {p} exists and is not a folder")
        except OSError as exc:  # a name too long, a folder that cannot be looked into
            raise FolderError(f"output {p}: {exc.strerror}") from None
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            self._lock.take(f"output {p}: another run is writing into it now")
        except OSError as exc:
            raise FolderError(f"output {p}: cannot create it ({exc.strerror}: "
                              f"{exc.filename})") from None
        self._created = not p.exists()
        try:
            self._claim(p)
        except FolderError:
            self._lock.release()
            raise
        try:
            p.mkdir(parents=True, exist_ok=True)
            probe = p / ".write-test"
            probe.write_text("")
            probe.unlink()
            (p / MARKER).write_text("A run folder written by Duet (duet run --overwrite may "
                                    "replace it).\n")
        except OSError as exc:
            self._put_back()
            self._lock.release()
            raise FolderError(f"output {p}: cannot write there ({exc.strerror})") from None
        return self

    def _claim(self, p: Path) -> None:
        """Refuse ``p`` or set its old run aside (see the module docstring)."""
        if not p.is_dir() or not any(os.scandir(p)):
            return
        if not holds_run(p):
            raise FolderError(f"output {p} holds files that are not a Duet run "
                              f"({_names(foreign_files(p) or sorted(os.listdir(p)))}); "
                              "a run writes only into a new or empty folder or one of its "
                              "own: choose another --out")
        if not self.overwrite:
            raise FolderError(f"output {p} holds a run already; choose another --out or "
                              "give --overwrite (the old run is kept until the new one "
                              "completes)")
        foreign = foreign_files(p)
        if foreign:
            raise FolderError(f"output {p} holds a run and files Duet did not write "
                              f"({_names(foreign)}), which --overwrite would delete with "
                              "the old run: move them out first, or choose another --out")
        here = Path.cwd().resolve()
        if here == p or p in here.parents:
            raise FolderError(f"output {p} is the current folder or holds it; replacing it "
                              "would move it away from under the command: run from outside "
                              "it or choose another --out")
        aside = previous(p)
        if aside.exists() or aside.is_symlink():
            raise FolderError(f"output {p}: {aside} is left from an --overwrite run that did "
                              "not finish, and holds the run from before it; move or delete "
                              f"{aside}, then run again")
        p.rename(aside)
        self._aside = aside

    def abandon(self) -> None:
        """The run was rejected before anything ran: the folder is no run folder after all
        (and is gone again if the run made it and nothing else is in it)."""
        (self.path / MARKER).unlink(missing_ok=True)
        if self._created and self._aside is None and not any(os.scandir(self.path)):
            self.path.rmdir()

    def __exit__(self, *exc) -> None:
        try:
            if self._aside is not None:
                if self.completed:
                    shutil.rmtree(self._aside)
                    self._aside = None
                else:
                    self._put_back(keep_new=True)
        finally:
            self._lock.release()

    def _put_back(self, keep_new: bool = False) -> None:
        if self._aside is None:
            return
        if self.path.exists():
            left = [e.name for e in os.scandir(self.path) if e.name != MARKER]
            if keep_new and left:
                self.path.rename(unused(self.path, ".unfinished"))
            else:  # nothing of the new run in it
                shutil.rmtree(self.path)
        self._aside.rename(self.path)
        self._aside = None


class SweepFolder:
    """Context manager around a sweep: ``with SweepFolder(out) as f: ...`` makes the folder
    if missing and holds its lock; ``f.restart()`` sets what is in it aside (see the module
    docstring)."""

    LOCK = ".sweep.lock"

    def __init__(self, out: str | Path):
        self.path = Path(out)
        self._lock = Lock(self.path / self.LOCK)

    def __enter__(self) -> SweepFolder:
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise FolderError(f"--out {self.path}: cannot be the sweep's folder "
                              f"({exc.strerror}" + (": a file is in the way"
                                                    if self.path.exists() else "") + ")"
                              ) from None
        self._take(self._lock)
        return self

    def _take(self, lock: Lock) -> None:
        lock.take(f"{self.path}: another sweep is running into this folder")

    def restart(self) -> None:
        """Move the folder to ``NAME.previous`` (an older one there is deleted) and start an
        empty one, its lock taken before the old one is let go."""
        aside = previous(self.path)
        if aside.exists():
            shutil.rmtree(aside)
        self.path.rename(aside)
        self.path.mkdir(parents=True)
        old, self._lock = self._lock, Lock(self.path / self.LOCK)
        try:
            self._take(self._lock)
        finally:
            old.release()

    def __exit__(self, *exc) -> None:
        self._lock.release()
