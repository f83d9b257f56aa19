"""What Duet does with SIGINT, SIGTERM and SIGHUP (a closed terminal counts as SIGTERM).

Two ways, each for a stretch of code:

* :func:`noting`: the signals are only noted (a list the caller checks at safe points);
  a run keeps this from building its components until ``summary.json`` is written, so a
  second signal, however soon after the first, only adds to the list.
* :func:`raising`: the signal raises :class:`Interrupted` where the main thread is (as
  Python's own SIGINT raises KeyboardInterrupt), for code that may stop anywhere.

A signal whose handler is ``SIG_IGN`` when either starts stays ignored (``nohup``, a batch's
worker processes); the handlers before are put back at the end. Besides:

* :func:`alarm`: an exception raised in the main thread once a stretch of code has run for
  too long (SIGALRM; a batch job's timeout).
* :func:`leave_to_parent`: SIGINT and SIGHUP ignored for good (a worker process: a
  terminal's Ctrl-C and hang-up reach its whole process group, and its parent decides).
"""

from __future__ import annotations

import contextlib
import signal
import threading

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP arrived (a BaseException, as KeyboardInterrupt is, so that
    no component's error handling takes it for a failure)."""

    def __init__(self, signum: int):
        super().__init__(signal_name(signum))
        self.signum = signum


def signal_name(signum: int) -> str:
    """The signal's name, as a summary and a message give it (``SIGTERM``)."""
    return signal.Signals(signum).name


def signal_number(name: str) -> int:
    """The number of the signal called ``name`` (``SIGTERM``: 15)."""
    return int(signal.Signals[name])


def exit_code(signum: int) -> int:
    """The shell's convention: 128 + the signal's number (130 SIGINT, 143 SIGTERM, 129
    SIGHUP)."""
    return 128 + int(signum)


@contextlib.contextmanager
def _handling(handler):
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    try:
        for sig in HANDLED:
            if signal.getsignal(sig) is not signal.SIG_IGN:
                old[sig] = signal.signal(sig, handler)
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


@contextlib.contextmanager
def noting(noted: list[int]):
    """Append each signal that arrives to ``noted`` (and do nothing else)."""
    with _handling(lambda signum, _frame: noted.append(signum)):
        yield noted


def _raise(signum, _frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def raising():
    """Raise :class:`Interrupted` in the main thread when a signal arrives."""
    with _handling(_raise):
        yield


def leave_to_parent() -> None:
    """Ignore SIGINT and SIGHUP in this process from now on (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)


@contextlib.contextmanager
def alarm(seconds: float | None, error):
    """Raise ``error()`` in the main thread when the block has run ``seconds`` (s) of wall
    time; nothing when ``seconds`` is None or in another thread. The timer and the handler
    before are put back at the end."""
    if seconds is None or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expired(_signum, _frame):
        raise error()

    old = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
