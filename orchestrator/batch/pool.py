"""The local backend: a batch's jobs on this machine, in this process one after the other
(one worker) or in a pool of worker processes (:mod:`.worker`).

On SIGINT, SIGTERM or SIGHUP the pool's queued jobs are cancelled and its workers stopped
(SIGTERM: a run writes its summary as interrupted; what is still alive after ``GRACE_S`` is
killed), and :class:`orchestrator.signals.Interrupted` is raised. In this process a run
notes the signal itself and ends as interrupted; the batch then stops the same way.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from .. import signals
from .job import Job, run_job
from .rows import INTERRUPTED, failed_row
from .worker import start_worker

GRACE_S = 2.5  # what a stopped worker gets to finish writing its run, before SIGKILL
POLL_S = 0.2  # how soon a noted signal is acted on while the workers run
# One thread per run: the runs share the cores, and their loop timings would otherwise
# measure the native libraries' thread pools fighting over them.
ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class Local:
    """``workers`` processes (default: one per core); 1: this process."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1

    def rows(self, jobs: list[Job]) -> Iterator[tuple[Job, dict]]:
        """Run ``jobs``, yielding each with its row as it finishes."""
        if self.workers <= 1:
            yield from _here(jobs)
        elif jobs:
            yield from _in_pool(jobs, self.workers)


def _here(jobs: list[Job]) -> Iterator[tuple[Job, dict]]:
    for job in jobs:
        row = run_job(job)
        if row["status"] == INTERRUPTED:  # the signal was meant for this process
            raise signals.Interrupted(signals.signal_number(row["error"]))
        yield job, row


def _in_pool(jobs: list[Job], workers: int) -> Iterator[tuple[Job, dict]]:
    for var in ONE_THREAD:
        os.environ.setdefault(var, "1")
    pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                               initializer=start_worker, initargs=(os.getpid(),))
    futures, noted = {}, []
    try:
        with signals.noting(noted):  # acted on between waits, never inside one
            futures = {pool.submit(run_job, j): j for j in jobs}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                if noted:
                    raise signals.Interrupted(noted[0])
                for fut in done:
                    yield futures[fut], _row_of(fut, futures[fut])
    except BaseException:  # a signal, or the caller stopping early
        stop_pool(pool, futures)
        raise
    pool.shutdown()


def _row_of(fut, job: Job) -> dict:
    try:
        return fut.result()
    except Exception as exc:  # the worker process died (a run's own errors are rows)
        return failed_row(job.fields, f"worker failed: {exc}")


def stop_pool(pool, futures) -> None:
    """Cancel what has not started, SIGTERM the workers, SIGKILL what is left after
    GRACE_S, and wait for them."""
    for f in futures:
        f.cancel()
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + GRACE_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            p.kill()
            p.join(1.0)
