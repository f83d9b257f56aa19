"""The FMI scalars of a native law and where each lives in the C instance's memory.

Value references are the scalars' positions (0, 1, ...) in declaration order, as in the
Python FMUs (fmu.export.slave.scalars); an FMI 3 FMU has ``time`` after them. Reals are
stored in the array ``r``, integers, booleans and string codes in ``n``, the law's state in
``x`` (states in the order of ``initial_state``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..component import scalar_names, scalar_units
from ..export.units import fmi_unit
from .spec import NativeLaw


@dataclass(frozen=True)
class NativeScalar:
    """One FMI scalar of a native FMU."""

    vr: int
    name: str
    type: str  # real, integer, boolean, string
    causality: str  # parameter, input, output
    variability: str  # fixed, tunable, continuous
    start: object  # float, int, bool or str (an output's: its value before the first step)
    unit: str | None
    description: str
    variable: str
    store: int  # index into r (reals) or n (the others)


def scalars(law: NativeLaw) -> list[NativeScalar]:
    """The law's FMI scalars in value-reference order."""
    out, nr, nn = [], 0, 0
    for var in law.variables:
        units = scalar_units(var)
        starts = list(var.start_value()) if var.type == "real" else [var.default()]
        variability = ("tunable" if var.tunable else "fixed") if var.causality == "parameter" \
            else "continuous"
        for i, sname in enumerate(scalar_names(var)):
            if var.type == "real":
                store, nr = nr, nr + 1
                unit = fmi_unit(units[i], f"{law.name}.{sname}")
                start = float(starts[i])
            else:
                store, nn = nn, nn + 1
                unit, start = None, starts[0]
            out.append(NativeScalar(len(out), sname, var.type, var.causality, variability,
                                    start, unit,
                                    var.description + (f" [{i + 1}]" if var.size > 1 else ""),
                                    var.name, store))
    return out


def first_store(law: NativeLaw, name: str) -> int:
    """Index in ``r`` (or ``n``) of variable ``name``'s first scalar."""
    return next(s.store for s in scalars(law) if s.variable == name)


def state_offsets(law: NativeLaw) -> dict[str, int]:
    """Index in ``x`` of each state's first entry."""
    out, k = {}, 0
    for s, n in law.state_sizes().items():
        out[s] = k
        k += n
    return out


def initial_state(law: NativeLaw) -> list[float]:
    """The state vector ``x`` at the start."""
    return [float(v) for s in law.initial_state
            for v in np.asarray(law.initial_state[s], float).reshape(-1)]
