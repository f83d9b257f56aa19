"""FMI 3.0 co-simulation adapter of the generic slave, on pythonfmu3."""

from __future__ import annotations

import weakref
from xml.etree.ElementTree import Element

from pythonfmu3 import Boolean, DefaultExperiment, Float64, Fmi3Causality, Fmi3Slave, String
from pythonfmu3.enums import Fmi3Initial, Fmi3Status, Fmi3Variability
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.unit import Unit
from pythonfmu3.variables import Int32

from .slave import SlaveCore
from .units import UNITS

_TYPES = {"real": Float64, "integer": Int32, "boolean": Boolean, "string": String}


class Fmi3Adapter(SlaveCore, Fmi3Slave):
    """A Duet component as an FMI 3.0 slave (the generated script names the component)."""

    def __init__(self, **kwargs):
        Fmi3Slave.__init__(self, **kwargs)
        self._core_init(DefaultExperiment)
        self.register_units([Unit(n, **UNITS[n])
                             for n in sorted({s.unit for s in self.scalars if s.unit} | {"s"})])
        self.register_scalars(_TYPES, Fmi3Causality, Fmi3Variability, Fmi3Initial.calculated,
                              {s: {"unit": s.unit} for s in self.scalars if s.unit})
        # FMI 3 wants one independent variable: time, after the component's scalars.
        self._time_vr = len(self.values)
        self.values.append(0.0)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time", unit="s",
                                       getter=self.time_getter()))

    def time_getter(self):
        """The time variable's getter (through a weak reference: no cycle keeps the instance
        alive once its host frees it, fmu.export.slave)."""
        me = weakref.ref(self)
        return lambda: me().values[me()._time_vr]

    # -- fast value transfer ------------------------------------------------------------------
    def get_float64(self, vrs):
        return self.core_get(vrs)

    def set_float64(self, vrs, values):
        self.core_set(vrs, values)

    get_int32 = get_boolean = get_string = get_float64
    set_int32 = set_boolean = set_string = set_float64

    def step_failed(self, exc):
        """pythonfmu3's wrapper returns the status of a result: fmi3Error (logged already)."""
        return Fmi3StepResult(status=Fmi3Status.error)

    def after_step(self, t_end: float) -> None:
        self.values[self._time_vr] = t_end

    def report(self, text: str) -> None:
        self.log(text, Fmi3Status.error)

    def to_xml(self, model_options=None) -> Element:
        root = super().to_xml(model_options or {})
        # pythonfmu3 0.3 copies a stale flag into this attribute; the slave does handle it.
        cs = root.find("CoSimulation")
        cs.set("canHandleVariableCommunicationStepSize", "true")
        cs.set("canGetAndSetFMUState", "true")  # SlaveCore._get_fmu_state and the rest
        cs.set("canSerializeFMUState", "true")
        # Outputs are computed in doStep and held until the next one: none depends on an
        # input directly (no direct feedthrough). FMI 3.0 Sec. 2.4.8: ``dependencies``
        # absent means "depends on all knowns", an empty list "on none".
        for el in root.find("ModelStructure").iter("Output"):
            el.set("dependencies", "")
        for s, el in zip(self.scalars, root.find("ModelVariables"), strict=False):
            if s.type == "real" and s.start is not None:  # exact (pythonfmu3 writes 16 digits)
                el.set("start", repr(float(s.start)))
        self.describe_tool(root)
        return root
