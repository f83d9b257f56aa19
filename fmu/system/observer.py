"""What a master tells while it runs (libcosim's observer is the model): ``initialized``
once before the first tick, ``tick_done`` after each tick (a true return value ends the run
after that tick), ``finished`` once at the end, also when a tick raised
(:meth:`fmu.system.master.Master.run`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .master import Master


class Observer:
    """What :meth:`Master.run` tells (see there); each method does nothing unless
    overridden."""

    def initialized(self, master: Master) -> None:
        pass

    def tick_done(self, master: Master) -> bool | None:
        return None

    def finished(self, master: Master) -> None:
        pass


class EachTick(Observer):
    """An observer that calls ``fn(master)`` after each tick."""

    def __init__(self, fn):
        self.tick_done = lambda master: fn(master) and None
