"""Progress on stderr: a tqdm bar on a terminal, else one plain line at most every 5 s.

A log (CI, a pipe, a file) gets ``duet run: 37 % (4400 of 12000 ticks), t=4.40s rtf=1.25``
lines, never more often than ``EVERY`` seconds of wall time, and one at the end; nothing
ever goes to stdout.
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

EVERY = 5.0  # s of wall time between two plain progress lines


class Progress:
    """``update(n)`` adds n done units; ``postfix(**kw)`` sets what follows the count."""

    def __init__(self, total: int, desc: str, unit: str, stream=None):
        self.total, self.desc, self.unit = total, desc, unit
        self.stream = stream or sys.stderr
        self.done = 0
        self._post = ""
        self._bar = None
        if getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, desc=desc, leave=False, file=self.stream)
        self._last = time.monotonic()

    def postfix(self, **kw) -> None:
        if self._bar is not None:
            self._bar.set_postfix(**kw)
        self._post = " ".join(f"{k}={v}" for k, v in kw.items())

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif time.monotonic() - self._last >= EVERY:
            self._line()

    def _line(self) -> None:
        self._last = time.monotonic()
        self._printed = self.done
        pct = 100.0 * self.done / self.total if self.total else 100.0
        tail = f", {self._post}" if self._post else ""
        print(f"{self.desc}: {pct:.0f} % ({self.done} of {self.total} {self.unit}s){tail}",
              file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.done and self.done != getattr(self, "_printed", None):
            self._line()  # the last line once (update may just have printed it)


HEARTBEAT = 15.0  # s of wall time between two "still at it" lines


@contextmanager
def heartbeat(note, what: str, every: float = HEARTBEAT):
    """Lines to ``note`` (a callable taking a line; None: silent) around a long step: ``what
    ...`` before, ``what: still at it (N s)`` every ``every`` seconds, ``what: done in N s``
    after (wall times are for the reader, never checked)."""
    if note is None:
        yield
        return
    import threading

    start = time.monotonic()
    stop = threading.Event()

    def beat():
        while not stop.wait(every):
            note(f"{what}: still at it ({time.monotonic() - start:.0f} s)")

    note(f"{what} ...")
    t = threading.Thread(target=beat, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join()
    note(f"{what}: done in {time.monotonic() - start:.1f} s")
