"""A batch's job: one run (a configuration: its file, mode and overrides) into its own
folder, and :func:`run_job`, which runs it in whatever process calls it and returns its row
(:mod:`.rows`)."""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .. import signals
from .rows import COMPLETED, FAILED, INTERRUPTED
from .worker import leave_if_worker


class JobTimeout(RuntimeError):
    """A job ran past its timeout. Not Python's TimeoutError: that is an OSError, which code
    reading files or compiling a law may catch and go on from (a job was seen to complete
    that way, its timeout swallowed)."""


@dataclass(frozen=True)
class Finished:
    """What a run left, for a job's ``read``: its summary, resolved configuration and folder,
    and whether it ended as the job expected."""

    summary: dict
    config: object  # orchestrator.config.RunConfig
    folder: Path
    ok: bool


@dataclass(frozen=True)
class Job:
    """One run of a batch.

    ``fields`` start its row; ``read`` (a module-level function, or a partial of one, so
    that it travels to a worker process) turns the :class:`Finished` run into more of its
    row; ``expect`` is the run's status the job expects (a run made to fail may be
    ``failed``); ``timeout`` (s) fails the job when it runs longer (SIGALRM, in a process's
    main thread: in this process, a pool's worker or a Ray task).
    """

    config: str
    mode: str | None
    overrides: tuple[str, ...]
    out: str
    fields: dict = field(default_factory=dict)
    read: Callable[[Finished], dict] | None = None
    expect: str = COMPLETED
    timeout: float | None = None

    @property
    def key(self) -> str:
        """The job's name for a reader: its run folder's."""
        return Path(self.out).name


def _expired(timeout: float):
    return lambda: JobTimeout(f"timed out after {timeout} s")


def run_job(job: Job) -> dict:
    """Run ``job`` and return its row; never raises (a failed run is a row with its error).
    A run a signal interrupted is a row with status ``interrupted`` and the signal's name as
    its error, except in a pool's worker, which then exits (its batch is stopping)."""
    from ..config import load
    from ..run import run

    row = dict(job.fields)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    t0 = time.perf_counter()
    try:
        with signals.alarm(job.timeout, _expired(job.timeout)):
            cfg = load(job.config, job.mode, list(job.overrides))
            summary = run(cfg, job.out, progress=False, overwrite=True)
            status = summary["status"]
            if status == INTERRUPTED:
                leave_if_worker(signals.signal_number(summary["signal"]))
            ok = status == job.expect
            if job.read is not None:
                row.update(job.read(Finished(summary, cfg, Path(job.out), ok)))
        if status == INTERRUPTED:
            row.update(status=INTERRUPTED, error=summary["signal"])
        elif ok:
            row.update(status=COMPLETED, error="")
        else:
            row.update(status=FAILED, error=summary.get("error")
                       or f"the run ended {status}, where {job.expect} was expected")
    except Exception as exc:  # a failed job is a row, not the end of the batch
        row.update(status=FAILED, error=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=4))
    row["wall_s"] = time.perf_counter() - t0
    return row
