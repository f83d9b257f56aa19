"""Claiming a run's output folder: one run at a time, and no run destroys another.

* A new or empty folder is written in place (a killed run leaves its partial recording).
* A folder that holds a run (``summary.json``, ``config.toml`` or a recording) is refused
  unless ``overwrite``; then the old run is moved aside to ``NAME.previous`` and the new
  one written in place. If the new run completes, the old one is deleted; if it does not,
  the old one is put back and what the new one computed is kept as ``NAME.unfinished``.
* Two runs into one folder at once: the second is refused. The lock is ``flock`` on
  ``.NAME.lock`` beside the folder, which the kernel releases when the process ends, so a
  killed run leaves no stale lock.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

RUN_FILES = ("summary.json", "config.toml", "signals.parquet", "signals.arrows")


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


def holds_run(path: Path) -> bool:
    return path.is_dir() and any((path / f).exists() for f in RUN_FILES)


class RunFolder:
    """Context manager around a run: ``with RunFolder(out, overwrite) as f: ...``; set
    ``f.completed = True`` when the run completed."""

    def __init__(self, out: str | Path, overwrite: bool = False):
        self.path = _target(out)
        self.overwrite = overwrite
        self.completed = False
        self._aside: Path | None = None
        self._lock_fd: int | None = None

    def __enter__(self) -> RunFolder:
        p = self.path
        try:
            if p.exists() and not p.is_dir():
                raise FolderError(f"output {p} exists and is not a folder")
        except OSError as exc:  # a name too long, a folder that cannot be looked into
            raise FolderError(f"output {p}: {exc.strerror}") from None
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            lock = p.parent / f".{p.name}.lock"
            self._lock_fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise FolderError(f"output {p}: cannot create it ({exc.strerror}: "
                              f"{exc.filename})") from None
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._release()
            raise FolderError(f"output {p}: another run is writing into it now") from None
        if holds_run(p):
            if not self.overwrite:
                self._release()
                raise FolderError(f"output {p} holds a run already; choose another --out or "
                                  "give --overwrite (the old run is kept until the new one "
                                  "completes)")
            here = Path.cwd().resolve()
            if here == p or p in here.parents:
                self._release()
                raise FolderError(f"output {p} is the current folder or holds it; replacing "
                                  "it would move it away from under the command: run from "
                                  "outside it or choose another --out")
            self._aside = p.with_name(p.name + ".previous")
            if self._aside.exists():
                shutil.rmtree(self._aside)
            p.rename(self._aside)
        try:
            p.mkdir(parents=True, exist_ok=True)
            probe = p / ".write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            self._put_back()
            self._release()
            raise FolderError(f"output {p}: cannot write there ({exc.strerror})") from None
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._aside is not None:
                if self.completed:
                    shutil.rmtree(self._aside)
                else:
                    self._put_back(keep_new=True)
        finally:
            self._release()

    def _put_back(self, keep_new: bool = False) -> None:
        if self._aside is None:
            return
        if self.path.exists():
            if keep_new:
                kept = self.path.with_name(self.path.name + ".unfinished")
                if kept.exists():
                    shutil.rmtree(kept)
                self.path.rename(kept)
            else:
                shutil.rmtree(self.path)
        self._aside.rename(self.path)
        self._aside = None

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor releases the flock
            self._lock_fd = None
