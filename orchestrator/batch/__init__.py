"""Batches: many independent runs, each a :class:`Job` (a run configuration and the folder
it writes), run by a backend that yields each job with its row (:mod:`.rows`: one row format, one
status vocabulary). Sweeps (``orchestrator.sweep``) and the reproduction
(``orchestrator.reproduce``) are batches.

Two backends: :class:`Local` (this process, or a pool of worker processes; the default) and
:class:`Ray` (a local Ray or a cluster; Ray is an optional extra, imported only when that
backend runs). Either stops on SIGINT, SIGTERM or SIGHUP with
:class:`orchestrator.signals.Interrupted`, the rows finished before handed over already.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable

from .job import Finished, Job, JobTimeout, run_job
from .on_ray import Ray, Unavailable, end_leftover_ray
from .pool import Local
from .rows import COMPLETED, FAILED, INTERRUPTED, STATUSES, counts, failed_row

__all__ = ["COMPLETED", "FAILED", "INTERRUPTED", "STATUSES", "Finished", "Job", "JobTimeout",
           "Local", "Ray", "Unavailable", "counts", "end_leftover_ray", "failed_row",
           "run_batch", "run_job"]


def run_batch(jobs: list[Job], backend, on_row: Callable[[dict], None],
              progress: str | None = None) -> None:
    """Run ``jobs`` on ``backend`` (default :class:`Local`), handing each row to ``on_row`` as
    its job finishes; ``progress`` names the progress display on stderr (None: none), which
    counts the runs and the failed ones and names the last."""
    from ..progress import Progress

    bar = Progress(len(jobs), progress, "run") if progress else None
    failed = 0
    try:
        with contextlib.closing((backend or Local()).rows(jobs)) as rows:
            for job, row in rows:
                on_row(row)
                if bar is not None:
                    failed += row["status"] != COMPLETED
                    bar.postfix(failed=failed, last=job.key)
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
