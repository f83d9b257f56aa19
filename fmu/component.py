"""The component interface: FMI co-simulation semantics for in-process components.

A component declares its variables (name, causality, size, unit, description, start value)
and goes through the FMI lifecycle, which the master drives in this order:

    setup(parameters)      parameters set before initialization (FMI: instantiate + set)
    initialize()           outputs hold their initial values afterwards (FMI: init mode)
    set_inputs(values)     inputs for the coming step (a master that checked its
                           connections once calls take_inputs: no checks, no copies)
    do_step(t, h)          advance from t to t + h (FMI: doStep)
    get_outputs()          outputs at t + h
    terminate()

Communication step. A component whose law runs at a period P (the observer, the admittance,
the MPC, the EMPC: :attr:`Component.period_parameter` names the law's parameter that is P)
takes n = h / P internal steps in ``do_step(t, h)``, the k-th at t + k P with the inputs
held, when h is a whole multiple of P within 1 ns (Duet's master hands h = t(n+p) - t(n)
from integer nanoseconds, so h is a multiple up to rounding); any other h is a ValueError
(:meth:`Component.substeps`). The others have no period of their own: the reference is a
function of time (evaluated at t + h), the contact QP and the constant source are memoryless
maps of their inputs (n evaluations of the same inputs give one evaluation's result), and
these take any h > 0; the estimator averages the held inputs over its window and takes an h
of a whole number of its sensor_rate samples (fmu.components.estimator); the plant
integrates over h at its own DART time step (plant_dart.Plant.step checks h against it). A
component's ``period`` in a run configuration and its law's period parameter are one value:
:meth:`Component.bind_period` makes the first the source of the second and refuses a
configuration that gives both differently.

State. :meth:`Component.get_state` returns everything the next step depends on (the law's
memory, the inputs last set, the outputs, the parameters) as a copy; :meth:`Component.set_state`
puts an instance of the same component, set up with the same fixed parameters, back into it,
so that the steps after a restore repeat those after the save (an FMU's getFMUstate /
setFMUstate use it). Components keep their outputs in ``self._out``.

Vectors are one variable of size n here; an FMU flattens them to n scalars with FMI
structured names (``ft_l[1]`` ... ``ft_l[6]``, see :func:`scalar_names`).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

CAUSALITIES = ("input", "output", "parameter")
TYPES = ("real", "integer", "boolean", "string")


@dataclass(frozen=True)
class Variable:
    """One declared variable of a component."""

    name: str
    causality: str
    size: int = 1
    unit: str = "1"
    description: str = ""
    start: tuple | float | int | bool | str = ()
    type: str = "real"
    #: per-scalar units when they do not follow the ``unit`` pattern (FMUs read from XML)
    units: tuple = ()
    #: a parameter the component can take new values of between steps (Component.tune)
    tunable: bool = False
    #: a parameter's interval (lo, hi, lo_closed, hi_closed), () when not declared: what
    #: ``duet describe`` shows; a test holds each against the component's own checks
    bounds: tuple = ()

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"variable {self.name!r}: causality must be one of {CAUSALITIES}")
        if self.type not in TYPES:
            raise ValueError(f"variable {self.name!r}: type must be one of {TYPES}")
        if int(self.size) != self.size or self.size < 1:
            raise ValueError(f"variable {self.name!r}: size must be a positive integer")
        if self.type != "real" and self.size != 1:
            raise ValueError(f"variable {self.name!r}: only real variables can be vectors")
        if self.units and len(self.units) != self.size:
            raise ValueError(f"variable {self.name!r}: units must give {self.size} entries")

    def start_value(self) -> np.ndarray:
        """Start of a real variable as a 1-D array (zeros when none is declared)."""
        if self.type != "real":
            raise ValueError(f"variable {self.name!r} is a {self.type}, not a real vector")
        if isinstance(self.start, tuple) and not self.start:
            return np.zeros(self.size)
        v = np.asarray(self.start, dtype=float).reshape(-1)
        if v.shape != (self.size,):
            raise ValueError(f"variable {self.name!r}: start must have {self.size} values")
        return v

    def coerce(self, value) -> list:
        """A value given for this variable as its scalars' values (real: size checked)."""
        if self.type == "real":
            v = np.asarray(value, dtype=float).reshape(-1)
            if v.size != self.size:
                raise ValueError(f"variable {self.name!r} takes {self.size} values, "
                                 f"got {v.size}")
            return [float(x) for x in v]
        return [{"integer": int, "boolean": bool, "string": str}[self.type](value)]

    def bounds_text(self) -> str:
        """The interval as a reader writes it, e.g. ``(0, inf)`` or ``[0, 1]``; "" if none."""
        if not self.bounds:
            return ""
        lo, hi, lo_closed, hi_closed = self.bounds
        return f"{'[' if lo_closed else '('}{lo:g}, {hi:g}{']' if hi_closed else ')'}"

    def default(self):
        """The value a component uses when a parameter is not given: its declared start."""
        if self.type == "real":
            v = self.coerce(self.start_value())
            return v[0] if self.size == 1 else tuple(v)
        return self.coerce(self.start)[0]


#: the stop time of every FMU's default experiment: experiment A's (configs/experiment_a.toml), s
EXPERIMENT_STOP = 12.0
#: the string parameter every FMU has besides the declared ones: the parameters without an FMI
#: form as one JSON object (a native FMU has none of those: "{}" is its only value)
JSON_PARAMETER = Variable("parameters", "parameter", 1, "1", "further parameters as a JSON "
                          "object (those without an FMI variable, e.g. the plant's events)",
                          start="{}", type="string")

#: common parameter intervals (Variable.bounds)
POSITIVE = (0.0, math.inf, False, False)
NON_NEGATIVE = (0.0, math.inf, True, False)
UNIT_INTERVAL = (0.0, 1.0, True, True)


def law_parameters(cls, doc: dict, skip: tuple = (),
                   tunable: tuple = ()) -> tuple[Variable, ...]:
    """Parameter variables for the fields of a law's parameter dataclass ``cls``.

    ``doc`` maps each field to ``(unit, description)`` or ``(unit, description, bounds)``
    (:attr:`Variable.bounds`); the start is the field's default,
    so a component and its FMU fall back to the same value; those in ``tunable`` may change
    between steps (the component implements :meth:`Component.tune`). Fields in ``skip``
    and fields whose default is not a number, flag, text or tuple of numbers are left out
    (an FMU takes those in its ``parameters`` JSON text).
    """
    out = []
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        d = f.default if f.default is not dataclasses.MISSING else None
        if isinstance(d, bool):
            typ, size = "boolean", 1
        elif isinstance(d, int):
            typ, size = "integer", 1
        elif isinstance(d, float):
            typ, size = "real", 1
        elif isinstance(d, str):
            typ, size = "string", 1
        elif isinstance(d, tuple) and d and all(isinstance(x, int | float) for x in d):
            typ, size = "real", len(d)
        else:
            continue
        if f.name not in doc:
            raise ValueError(f"{cls.__name__}.{f.name}: no (unit, description) given")
        unit, desc, *bounds = doc[f.name]
        out.append(Variable(f.name, "parameter", size, unit, desc, start=d, type=typ,
                            tunable=f.name in tunable, bounds=bounds[0] if bounds else ()))
    return tuple(out)


def as_law_kwargs(params: dict) -> dict:
    """Parameters as a dataclass takes them: lists of numbers (TOML, FMI vectors) become
    tuples; other values (e.g. the plant's list of event tables) pass unchanged."""
    def conv(v):
        if isinstance(v, list) and all(isinstance(x, int | float) for x in v):
            return tuple(v)
        return v
    return {k: conv(v) for k, v in params.items()}


def scalar_names(var: Variable) -> list[str]:
    """FMI structured names of a variable's scalars (1-based, as FMI writes them)."""
    if var.size == 1:
        return [var.name]
    return [f"{var.name}[{i}]" for i in range(1, var.size + 1)]


def scalar_units(var: Variable) -> list[str]:
    """Unit of each scalar of a variable.

    ``unit`` is one unit, or several joined by ``|`` for vectors of 3-blocks: ``"N|N.m"``
    for a wrench (3 N, 3 N.m), ``"m|1"`` for a pose (3 m, then the quaternion's 4 in 1: the
    last unit takes the rest), ``"m|m/s"`` for a preview of [p, v] stacks (the pattern
    repeats when the size is a multiple of its length).
    """
    if var.units:
        return list(var.units)
    parts = var.unit.split("|")
    if len(parts) == 1:
        return parts * var.size
    block = 3 * len(parts)
    if var.size % block == 0:
        return [parts[(i // 3) % len(parts)] for i in range(var.size)]
    return [parts[min(i // 3, len(parts) - 1)] for i in range(var.size)]


class Component(ABC):
    """Base class of every in-process component (see the module docstring)."""

    #: the name configurations give it (``kind = ...``, fmu.components.BUILTIN)
    kind: str = ""
    #: declared variables; subclasses set this (a class attribute or in __init__)
    variables: tuple[Variable, ...] = ()
    #: the period it runs at in the papers (an FMU's default experiment step), s
    default_period: float = 1e-3
    #: the parameter of the law that is the component's period (None: it has none; see the
    #: module docstring)
    period_parameter: str | None = None
    #: tolerance of "h is a whole multiple of the period", s
    STEP_TOLERANCE = 1e-9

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
                raise ValueError(f"{self.kind or type(self).__name__}: unknown parameter(s) "
                                 f"{', '.join(unknown)}; its parameters are "
                                 f"{', '.join(sorted(known))} (duet describe "
                                 f"{self.kind or 'KIND'})")
        self.parameters = params

    def param(self, name: str):
        """A declared parameter's value: as given to :meth:`setup`, else its declared start."""
        if name in self.parameters:
            return self.parameters[name]
        return self.variable(name).default()

    def tune(self, changes: dict) -> None:
        """New values of tunable parameters, taking effect from the next step.

        Components with tunable parameters override :meth:`apply_tuning`; the check that
        every name is declared tunable is here.
        """
        for name in changes:
            var = self.variable(name)
            if var.causality != "parameter" or not var.tunable:
                raise ValueError(f"{type(self).__name__}: {name!r} is not a tunable parameter")
        self.parameters = {**self.parameters, **changes}
        self.apply_tuning(changes)

    def apply_tuning(self, changes: dict) -> None:
        """Apply tuned parameters (``self.parameters`` already holds them)."""
        raise ValueError(f"{type(self).__name__}: no tunable parameters")

    # -- period and communication step ------------------------------------------------------
    def bind_period(self, parameters: dict, period: float) -> dict:
        """``parameters`` with the law's period set to ``period`` (a run configuration's
        ``period`` of this component); ValueError if they give it with another value."""
        if self.period_parameter is None:
            return dict(parameters)
        return bind_period_parameter(dict(parameters), self.period_parameter, period,
                                     type(self).__name__)

    @property
    def period(self) -> float | None:
        """The law's period, s (None for a component without one)."""
        if self.period_parameter is None:
            return None
        return float(self.param(self.period_parameter))

    def substeps(self, h: float) -> int:
        """How many internal steps a communication step h takes (module docstring)."""
        name = type(self).__name__
        if not (np.isfinite(h) and h > 0):
            raise ValueError(f"{name}: communication step must be positive, got h = {h!r} s")
        P = self.period
        if P is None:
            return 1
        n = round(h / P)
        if n < 1 or abs(h - n * P) > self.STEP_TOLERANCE:
            raise ValueError(f"{name}: communication step h = {h!r} s is not a whole multiple "
                             f"of its period {P!r} s (within 1 ns)")
        return n

    # -- state ------------------------------------------------------------------------------
    def get_state(self) -> dict:
        """A copy of everything the next step depends on (module docstring)."""
        law = self.law_state()  # (a component without one says so here)
        return copy.deepcopy({"kind": type(self).__name__, "parameters": self.parameters,
                              "inputs": self._inputs, "outputs": self._out, "law": law})

    def set_state(self, state: dict) -> None:
        """Restore a state of :meth:`get_state` (the same state may be restored again)."""
        if not isinstance(state, dict) or state.get("kind") != type(self).__name__:
            raise ValueError(f"{type(self).__name__}: not a state of this component")
        state = copy.deepcopy(state)
        saved = state["parameters"]
        changed = {k for k in set(saved) | set(self.parameters)
                   if not _same(saved.get(k, _MISSING), self.parameters.get(k, _MISSING))}
        if changed:
            fixed = sorted(k for k in changed if k not in self._by_name
                           or not self._by_name[k].tunable or k not in saved)
            if fixed:
                raise ValueError(f"{type(self).__name__}: the state was saved with other "
                                 f"values of the fixed parameter(s) {', '.join(fixed)}")
            self.tune({k: saved[k] for k in sorted(changed)})
        self._inputs = state["inputs"]
        self._out = state["outputs"]
        self.set_law_state(state["law"])

    def law_state(self) -> dict:
        """The law's memory (components with one override this and :meth:`set_law_state`)."""
        raise NotImplementedError(f"{type(self).__name__} cannot save its state")

    def set_law_state(self, state: dict) -> None:
        raise NotImplementedError(f"{type(self).__name__} cannot restore a state")

    def accepts_any_parameter(self) -> bool:
        """Components whose parameters are a free-form mapping (e.g. the plant) say True."""
        return False

    @classmethod
    def check_parameters(cls, parameters: dict) -> None:
        """The checks a configuration's parameters must pass before anything runs
        (``duet validate``); raises ValueError. This default sets a fresh instance up and
        initializes it, which for the laws takes milliseconds; a component whose set-up is
        heavy (the plant builds a DART world) overrides it with its checks alone."""
        c = cls()
        c.setup(parameters)
        try:
            c.initialize()
        except (TypeError, KeyError) as exc:  # a wrong type or a missing field of a law
            raise ValueError(f"{cls.__name__}: {exc}") from None
        c.terminate()

    @abstractmethod
    def initialize(self) -> None:
        """Compute the initial outputs from the parameters."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # whether the inputs are just kept (then take_inputs needs no call of set_inputs)
        cls._plain_inputs = cls.set_inputs is Component.set_inputs

    def take_inputs(self, values: dict) -> None:
        """Inputs from a master that has checked its connections once (every name an input,
        every value a float array of the input's size): no checks and no copies. The arrays
        are the sources' outputs, so a component reads them and never changes them."""
        if self._plain_inputs:
            self._inputs.update(values)
        else:
            self.set_inputs(values)

    def set_inputs(self, values: dict) -> None:
        """Inputs for the coming step, checked (names, sizes) and kept as float arrays."""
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


_MISSING = object()


def _same(a, b) -> bool:
    if a is _MISSING or b is _MISSING:
        return a is b
    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except (TypeError, ValueError):
        return a == b


def bind_period_parameter(parameters: dict, name: str, period: float, where: str) -> dict:
    """Set ``parameters[name] = period``, refusing a different value already there."""
    period = float(period)
    if name in parameters and abs(float(parameters[name]) - period) > Component.STEP_TOLERANCE:
        raise ValueError(f"{where}: period = {period!r} s and parameter {name} = "
                         f"{parameters[name]!r} s are one value and differ; give the period "
                         "only")
    parameters[name] = period
    return parameters
