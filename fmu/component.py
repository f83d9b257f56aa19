"""The component interface: FMI co-simulation semantics for in-process components.

A component declares its variables (name, causality, size, unit, description, start value)
and goes through the FMI lifecycle, which the master drives in this order:

    setup(parameters)      parameters set before initialization (FMI: instantiate + set)
    initialize()           outputs hold their initial values afterwards (FMI: init mode)
    set_inputs(values)     inputs for the coming step
    do_step(t, h)          advance from t to t + h (FMI: doStep)
    get_outputs()          outputs at t + h
    terminate()

Vectors are one variable of size n here; an FMU flattens them to n scalars with FMI
structured names (``ft_l[1]`` ... ``ft_l[6]``, see :func:`scalar_names`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

CAUSALITIES = ("input", "output", "parameter")


@dataclass(frozen=True)
class Variable:
    """One declared variable of a component."""

    name: str
    causality: str
    size: int = 1
    unit: str = "1"
    description: str = ""
    start: tuple = ()

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"variable {self.name!r}: causality must be one of {CAUSALITIES}")
        if int(self.size) != self.size or self.size < 1:
            raise ValueError(f"variable {self.name!r}: size must be a positive integer")

    def start_value(self) -> np.ndarray:
        if not self.start:
            return np.zeros(self.size)
        v = np.asarray(self.start, dtype=float).reshape(-1)
        if v.shape != (self.size,):
            raise ValueError(f"variable {self.name!r}: start must have {self.size} values")
        return v


def scalar_names(var: Variable) -> list[str]:
    """FMI structured names of a variable's scalars (1-based, as FMI writes them)."""
    if var.size == 1:
        return [var.name]
    return [f"{var.name}[{i}]" for i in range(1, var.size + 1)]


class Component(ABC):
    """Base class of every in-process component (see the module docstring)."""

    #: declared variables; subclasses set this (a class attribute or in __init__)
    variables: tuple[Variable, ...] = ()

    def __init__(self):
        self._by_name = {v.name: v for v in self.variables}
        self._inputs = {v.name: v.start_value() for v in self.variables
                        if v.causality == "input"}
        self.parameters: dict = {}

    # -- declarations -----------------------------------------------------------------------
    def variable(self, name: str) -> Variable:
        try:
            return self._by_name[name]
        except KeyError:
            raise ValueError(f"{type(self).__name__}: no variable {name!r}; it has "
                             f"{', '.join(sorted(self._by_name))}") from None

    def of(self, causality: str) -> list[Variable]:
        return [v for v in self.variables if v.causality == causality]

    # -- lifecycle --------------------------------------------------------------------------
    def setup(self, parameters: dict | None = None) -> None:
        """Set parameters before initialization; unknown names raise ValueError."""
        params = dict(parameters or {})
        known = {v.name for v in self.of("parameter")}
        if known or self.accepts_any_parameter():
            unknown = sorted(set(params) - known) if not self.accepts_any_parameter() else []
            if unknown:
                raise ValueError(f"{type(self).__name__}: unknown parameter(s) "
                                 f"{', '.join(unknown)}")
        self.parameters = params

    def accepts_any_parameter(self) -> bool:
        """Components whose parameters are a free-form mapping (e.g. the plant) say True."""
        return False

    @abstractmethod
    def initialize(self) -> None:
        """Compute the initial outputs from the parameters."""

    def set_inputs(self, values: dict) -> None:
        for name, v in values.items():
            var = self.variable(name)
            if var.causality != "input":
                raise ValueError(f"{type(self).__name__}: {name!r} is not an input")
            a = np.asarray(v, dtype=float).reshape(-1)
            if a.shape != (var.size,):
                raise ValueError(f"{type(self).__name__}: input {name!r} needs {var.size} "
                                 f"values, got {a.size}")
            self._inputs[name] = a

    @property
    def inputs(self) -> dict:
        return self._inputs

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from t to t + h with the inputs last set."""

    @abstractmethod
    def get_outputs(self) -> dict:
        """Output values (name -> 1-D array of the declared size) at the current time."""

    def terminate(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        """Release resources (default: nothing)."""
