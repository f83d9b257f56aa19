"""A pool's worker processes: they die with the main process, and stop with it.

A worker leaves SIGINT and SIGHUP to its parent (:func:`orchestrator.signals.leave_to_parent`)
and gets SIGTERM when the main process ends (``PR_SET_PDEATHSIG`` on Linux, else a thread
that watches the parent's pid). A run in a worker notes SIGTERM, ends as interrupted with its
summary written, and the worker then exits (:func:`leave_if_worker`) instead of taking the
next queued job.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

from .. import signals

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_IN_WORKER = False


def start_worker(parent_pid: int) -> None:
    """A ProcessPoolExecutor initializer: the signals and the parent's death as above."""
    global _IN_WORKER
    _IN_WORKER = True
    signals.leave_to_parent()
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    else:
        threading.Thread(target=_watch, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:  # the parent died before the above took hold
        os._exit(1)


def _watch(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(0.5)
    os.kill(os.getpid(), signal.SIGTERM)


def leave_if_worker(signum: int) -> None:
    """In a worker: exit now, the way the signal asks (the main process is stopping)."""
    if _IN_WORKER:
        os._exit(signals.exit_code(signum))
