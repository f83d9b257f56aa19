"""The Ray backend: a batch's jobs as Ray tasks, on a local Ray it starts (``workers``
CPUs, default all cores) or on the cluster at ``address``. Ray is an optional extra
(``duet[sweep]``), imported only here and only when this backend runs.

A local Ray's processes are recorded in ``state_dir/.ray-pids.json`` while it runs, so that
the next batch into that folder ends what a SIGKILL left (:func:`end_leftover_ray`). Signals
are only noted while Ray waits (raising inside ``ray.wait``'s native code corrupts the
call) and raise :class:`orchestrator.signals.Interrupted` between waits; Ray then shuts down
with its tasks.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

from .. import signals
from . import processes
from .job import Job, run_job
from .rows import failed_row

RAY_PIDS = ".ray-pids.json"
POLL_S = 0.2  # s between two looks at the noted signals


class Unavailable(RuntimeError):
    """Ray is not installed."""


def end_leftover_ray(state_dir: Path) -> int:
    """End the Ray processes a killed batch into ``state_dir`` left running; returns how
    many."""
    f = Path(state_dir) / RAY_PIDS
    if not f.exists():
        return 0
    ended = processes.end(json.loads(f.read_text()))
    f.unlink()
    return ended


class Ray:
    """Ray tasks, one CPU each, never retried (a failed job is a row)."""

    def __init__(self, workers: int | None = None, address: str | None = None,
                 state_dir: str | Path = "."):
        self.workers, self.address, self.state_dir = workers, address, Path(state_dir)

    def rows(self, jobs: list[Job]) -> Iterator[tuple[Job, dict]]:
        """Run ``jobs``, yielding each with its row as it finishes."""
        if not jobs:  # (nothing to run needs no Ray)
            return
        try:
            import ray
        except ImportError:
            raise Unavailable("Ray is not installed") from None
        started_here = not ray.is_initialized()
        pids = self.state_dir / RAY_PIDS
        if started_here:
            self._start(ray, pids)
        noted = []
        try:
            with signals.noting(noted):
                remote = ray.remote(num_cpus=1, max_retries=0)(run_job)
                pending = {remote.remote(j): j for j in jobs}
                while pending:
                    ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
                    if noted:
                        raise signals.Interrupted(noted[0])
                    for ref in ready:
                        job = pending.pop(ref)
                        try:
                            row = ray.get(ref)
                        except Exception as exc:  # the worker died (a run's errors are rows)
                            row = failed_row(job.fields, f"worker failed: {exc}")
                        yield job, row
        finally:
            if started_here:
                ray.shutdown()
                pids.unlink(missing_ok=True)

    def _start(self, ray, pids: Path) -> None:
        end_leftover_ray(self.state_dir)
        kw = {"address": self.address} if self.address else {
            "num_cpus": self.workers or os.cpu_count() or 1}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
        if not self.address:  # the local Ray's processes, for a batch after a SIGKILL
            mine = processes.descendants([os.getpid()])
            pids.write_text(json.dumps(processes.record(mine)))
