"""Process trees, for ending what a killed batch left running.

A process is named by its number and its start time together, so that a number the system
has since given to another process is never touched. Start times are the system's (s since
the epoch), which a step of the wall clock (time synchronisation) can move by a second or
two: two start times count as one within ``SAME_START`` seconds (a process number is reused
only after the system has gone through the others, far longer than that).
"""

from __future__ import annotations

import psutil

SAME_START = 2.0  # s


def descendants(pids: list[int]) -> list[int]:
    """The processes below ``pids`` (children, their children, ...) that are running now."""
    out = []
    for pid in pids:
        try:
            out += [c.pid for c in psutil.Process(pid).children(recursive=True)]
        except psutil.Error:  # gone, or not ours to look into
            continue
    return list(dict.fromkeys(out))


def start_time(pid: int) -> float | None:
    """When the running process ``pid`` started (s since the epoch); None if it is gone or a
    zombie (gone but for its parent's wait)."""
    try:
        p = psutil.Process(pid)
        if p.status() == psutil.STATUS_ZOMBIE:
            return None
        return p.create_time()
    except psutil.Error:
        return None


def record(pids: list[int]) -> list[list]:
    """``[pid, start time]`` of each process, for :func:`running` and :func:`end` later."""
    return [[pid, start_time(pid)] for pid in pids]


def running(records: list[list]) -> list[int]:
    """The recorded processes still running (the same number, started at the same time)."""
    alive = []
    for pid, started in records:
        now = start_time(pid)
        if now is not None and started is not None and abs(now - started) <= SAME_START:
            alive.append(pid)
    return alive


def end(records: list[list]) -> int:
    """SIGKILL each recorded process still running and the processes below it; returns how
    many were ended."""
    alive = running(records)
    ended = 0
    for pid in dict.fromkeys(alive + descendants(alive)):
        try:
            psutil.Process(pid).kill()
            ended += 1
        except psutil.NoSuchProcess:
            pass
    return ended
