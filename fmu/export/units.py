"""The SI units the components use, as FMI UnitDefinitions (exponents of the base units)."""

from __future__ import annotations

#: unit name -> exponents of kg, m, s, rad (and a factor to them); "1" (dimensionless) has
#: no unit attribute
UNITS = {
    "m": {"m": 1},
    "mm": {"m": 1, "factor": 0.001},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "Hz": {"s": -1},
    "1/s": {"s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/s": {"kg": 1, "m": 1, "s": -3},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
}


def fmi_unit(name: str, where: str) -> str | None:
    """The unit attribute for ``name`` (None for "1"); unknown units raise naming ``where``."""
    if name == "1":
        return None
    if name not in UNITS:
        raise ValueError(f"{where}: unit {name!r} is not in fmu.export.units.UNITS")
    return name
