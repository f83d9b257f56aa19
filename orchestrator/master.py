"""The multi-rate master: :mod:`fmu.system.master` (the stepping engine lives in ``fmu/``,
which an FMU bundle carries, so that the chain FMU steps its members by the same rules);
this name is kept for the orchestrator's callers."""

from fmu.system.master import ComponentError, Connection, Master, Slot
from fmu.system.observer import EachTick, Observer

__all__ = ["ComponentError", "Connection", "EachTick", "Master", "Observer", "Slot"]
