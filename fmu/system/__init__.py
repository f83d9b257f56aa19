"""Co-simulation of several components on one integer tick clock (the semantics a master
and a chain FMU share; see :mod:`fmu.system.ticks` for how seconds become ticks)."""
