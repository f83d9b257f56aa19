"""What Duet does with SIGINT, SIGTERM and SIGHUP (a closed terminal counts as SIGTERM).

Two ways, each for a stretch of code:

* :func:`noting`: the signals are only noted (a list the caller checks at safe points);
  a run keeps this from building its components until ``summary.json`` is written, so a
  second signal, however soon after the first, only adds to the list.
* :func:`raising`: the signal raises :class:`Interrupted` where the main thread is (as
  Python's own SIGINT raises KeyboardInterrupt), for code that may stop anywhere.

A signal whose handler is ``SIG_IGN`` when either starts stays ignored (``nohup``, the
reproduction's worker processes); the handlers before are put back at the end.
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
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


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
