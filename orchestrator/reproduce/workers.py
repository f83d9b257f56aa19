"""The reproduction's worker processes: they die with the main process, and stop with it.

A worker ignores SIGINT and SIGHUP (a terminal's Ctrl-C or hang-up reaches its whole
process group; the main process decides), and gets SIGTERM when the main process ends
(``PR_SET_PDEATHSIG`` on Linux, else a thread that watches the parent's pid). A run in a
worker notes SIGTERM, ends as interrupted with its summary written, and the worker then
exits (:func:`leave_if_worker`) instead of taking the next queued run.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
GRACE_S = 2.5  # what a stopped worker gets to finish writing its run, before SIGKILL
_IN_WORKER = False


def start_worker(parent_pid: int) -> None:
    """A ProcessPoolExecutor initializer: the signals and the parent's death as above."""
    global _IN_WORKER
    _IN_WORKER = True
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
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
        os._exit(128 + int(signum))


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
